#!/usr/bin/env bash
# The follow-up job of a campaign array (submitted with --dependency=afterok:ARRAY_JOB_ID by
# campaigns/slurm/submit.sh): summarize the shared results directory and gate on it. It fails,
# naming the shard, if any shard is incomplete.
#   sbatch --dependency=afterok:JOB campaigns/slurm/finish.sbatch RESULTS_DIR MIN_SUCCESS
#SBATCH --job-name=reentry-check
#SBATCH --cpus-per-task=1
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: finish.sbatch RESULTS_DIR MIN_SUCCESS" >&2
  exit 2
fi
"${REENTRY:-reentry}" summarize "$1"
"${REENTRY:-reentry}" summarize "$1" --json > "$1/summary.json"
exec "${REENTRY:-reentry}" check "$1" --min-success "$2"
