#!/bin/sh
# A campaign spread over a Slurm array: one shard per task, then merge the shard files.
#
#   sbatch scripts/slurm_campaign.sh                      # the 16 shards
#   sbatch --dependency=afterok:<jobid> --wrap \
#     "muav-validate merge --experiment experiments/campaigns/paper_case_roa.toml --out results shards/*.json"
#
# Results are identical to a single `muav-validate sweep` of the same file, whatever the number
# of tasks or the threads per task.
#SBATCH --job-name=muav-roa
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --time=00:30:00
#SBATCH --output=shards/%x-%a.log
set -eu
EXPERIMENT=${EXPERIMENT:-experiments/campaigns/paper_case_roa.toml}
mkdir -p shards
exec muav-validate sweep --experiment "$EXPERIMENT" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --out shards --quiet
