#!/bin/sh
# Submits a campaign to Slurm in one command: the shard array (scripts/slurm_campaign.sh) and
# the merge that runs once every task succeeded (scripts/slurm_merge.sh).
#
#   scripts/slurm_submit.sh [sbatch options for the array]
#   EXPERIMENT=tests/data/ci_campaign.toml scripts/slurm_submit.sh --array=1-4 --cpus-per-task=1
#
# Runs from the repository's root whatever the current directory; logs go to shards/, the
# shard files to shards/<array job id>/, the merged report to RESULTS (default results/).
# EXPERIMENT and MUAV_VALIDATE: see scripts/slurm_common.sh.
set -eu
cd "$(dirname "$0")/.."
. scripts/slurm_common.sh
mkdir -p shards
array=$(sbatch --parsable --output='shards/%x-%A_%a.log' "$@" scripts/slurm_campaign.sh)
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --output='shards/%x-%j.log' \
  --export="ALL,SHARD_DIR=shards/$array" scripts/slurm_merge.sh)
merge=${merge%%;*}
echo "array job $array (shards in shards/$array), merge job $merge (results in ${RESULTS:-results})"
