#!/bin/sh
# One shard of a campaign per Slurm array task. Submit the array and its merge together with
#
#   scripts/slurm_submit.sh [sbatch options, e.g. --array=1-4 --cpus-per-task=2]
#
# or this script alone from the repository's root (`sbatch scripts/slurm_campaign.sh`: logs
# and shards/<array job id>/ in the root), then the merge (scripts/slurm_merge.sh). Results
# are identical to a single `muav-validate sweep` of the same file, whatever the number of
# tasks or the threads per task. EXPERIMENT and MUAV_VALIDATE: see scripts/slurm_common.sh.
#SBATCH --job-name=muav-roa
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --time=00:30:00
#SBATCH --output=%x-%A_%a.log
set -eu
cd "${SLURM_SUBMIT_DIR:-.}"
[ -f scripts/slurm_common.sh ] || { echo "submit from the repository's root ($PWD is not)" >&2; exit 2; }
. scripts/slurm_common.sh
out=${SHARD_DIR:-shards/${SLURM_ARRAY_JOB_ID:?not an array task: submit with sbatch}}
mkdir -p "$out"
exec "$bin" sweep --experiment "$EXPERIMENT" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$out" --quiet
