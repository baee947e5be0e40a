#!/bin/sh
# Merges the shard files of one array (SHARD_DIR) into the campaign's results (RESULTS,
# default results/): the report of a single sweep. scripts/slurm_submit.sh submits it after
# the array (afterok); by hand: sbatch --dependency=afterok:ID --export=ALL,SHARD_DIR=shards/ID
# scripts/slurm_merge.sh
#SBATCH --job-name=muav-merge
#SBATCH --time=00:10:00
#SBATCH --output=%x-%j.log
set -eu
cd "${SLURM_SUBMIT_DIR:-.}"
[ -f scripts/slurm_common.sh ] || { echo "submit from the repository's root ($PWD is not)" >&2; exit 2; }
. scripts/slurm_common.sh
: "${SHARD_DIR:?SHARD_DIR: the directory of the array's shard files}"
exec "$bin" merge --experiment "$EXPERIMENT" --out "${RESULTS:-results}" "$SHARD_DIR"/*.shard-*.json
