#!/usr/bin/env bash
# One array task of a campaign: shard $SLURM_ARRAY_TASK_ID of N, into the shared results
# directory. Always --resume: a retried, requeued or re-submitted task continues its shard from
# the complete part files instead of duplicating rows (reentry refuses a second live writer of
# the same shard, and a directory of another campaign text or shard count).
#
# Submit through campaigns/slurm/submit.sh, or by hand:
#   sbatch --array=0-$((N-1))%M --output=LOGS/task-%A_%a.log \
#          campaigns/slurm/campaign.sbatch CAMPAIGN.toml RESULTS_DIR N
# Environment: REENTRY (the binary, default `reentry` on PATH). The task's threads follow
# --cpus-per-task (SLURM_CPUS_PER_TASK).
#SBATCH --job-name=reentry-campaign
#SBATCH --cpus-per-task=1
#SBATCH --requeue
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: campaign.sbatch CAMPAIGN.toml RESULTS_DIR N" >&2
  exit 2
fi
campaign=$1
out=$2
n=$3
k=${SLURM_ARRAY_TASK_ID:?not an array task (submit with --array=0-$((n - 1)))}
echo "task ${SLURM_ARRAY_JOB_ID:-?}_${k} on $(hostname): shard ${k}/${n} of ${campaign} into ${out}"
exec "${REENTRY:-reentry}" run "$campaign" --shard "${k}/${n}" --out "$out" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" --resume
