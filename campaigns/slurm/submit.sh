#!/usr/bin/env bash
# Submit a campaign to Slurm as an array of N shard tasks (at most M running at once) into one
# shared results directory, and a follow-up job that runs `reentry summarize` and
# `reentry check` once every task has succeeded. Prints the two job ids.
#
#   campaigns/slurm/submit.sh CAMPAIGN.toml RESULTS_DIR N [M] [MIN_SUCCESS] [-- SBATCH_ARGS...]
#
# RESULTS_DIR must be on a file system every node sees. Per-task logs go to
# RESULTS_DIR/logs/task-<array job>_<task>.log. To re-run one task (killed, node lost):
#   sbatch --array=K --output=RESULTS_DIR/logs/task-%A_%a.log \
#          campaigns/slurm/campaign.sbatch CAMPAIGN.toml RESULTS_DIR N
# It resumes its shard (docs/cluster.md). Extra sbatch arguments (partition, account, time)
# follow `--`. Environment: REENTRY, the reentry binary (default: on PATH).
set -euo pipefail
usage="usage: submit.sh CAMPAIGN.toml RESULTS_DIR N [M] [MIN_SUCCESS] [-- SBATCH_ARGS...]"
[ $# -ge 3 ] || { echo "$usage" >&2; exit 2; }
campaign=$1 out=$2 n=$3
shift 3
m=$n
min_success=0.0
if [ $# -gt 0 ] && [ "$1" != "--" ]; then m=$1; shift; fi
if [ $# -gt 0 ] && [ "$1" != "--" ]; then min_success=$1; shift; fi
if [ $# -gt 0 ] && [ "$1" = "--" ]; then shift; fi
case "$n$m" in *[!0-9]*) echo "N and M must be positive integers; $usage" >&2; exit 2;; esac
[ "$n" -ge 1 ] && [ "$m" -ge 1 ] || { echo "N and M must be at least 1" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out/logs"
array=$(sbatch --parsable "$@" --array="0-$((n - 1))%${m}" \
  --output="$out/logs/task-%A_%a.log" \
  "$here/campaign.sbatch" "$campaign" "$out" "$n")
array=${array%%;*}
finish=$(sbatch --parsable "$@" --dependency="afterok:${array}" --kill-on-invalid-dep=yes \
  --output="$out/logs/finish-%j.log" \
  "$here/finish.sbatch" "$out" "$min_success")
finish=${finish%%;*}
echo "array ${array} (${n} tasks, at most ${m} at once), follow-up ${finish}"
