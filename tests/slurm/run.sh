#!/usr/bin/env bash
# The Slurm job-array test on a real single-node Slurm (issue 8; docs/cluster.md). Needs root:
# it installs Debian's slurm-wlm and munge when absent, writes a munge key and a minimal
# slurm.conf for this host under a temporary folder, starts munged, slurmctld and slurmd, and
# stops them by their pid files whatever the outcome.
#
#   tests/slurm/run.sh [REENTRY_BINARY]        (default target/release/reentry)
#
# 1. campaigns/ci_coefficient_error.toml as an array of 3 tasks (at most 2 at once) through
#    campaigns/slurm/submit.sh, with its afterok follow-up (summarize + check): the dataset must
#    equal a single-machine run row for row (wall-time columns aside).
# 2. A 30-run campaign (one part per run), 3 tasks: task 1 is cancelled mid-way (after its first
#    part), then just that task is re-submitted: the dataset must again equal the single-machine
#    run, with no duplicate and no lost run, and `reentry check` must name the missing shard
#    before the re-submission.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
bin=$(realpath "${1:-target/release/reentry}")
[ -x "$bin" ] || { echo "slurm test: no reentry binary at $bin (cargo build --release)" >&2; exit 1; }
[ "$(id -u)" = 0 ] || { echo "slurm test: needs root (it starts slurmctld, slurmd and munged)" >&2; exit 1; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi
python3 -c "import pyarrow" 2>/dev/null || python3 -m pip install --quiet pyarrow

work=$(mktemp -d /tmp/reentry-slurm.XXXXXX)
chmod 755 "$work"
host=$(hostname -s)
stop() {
  # Stop what this test started, by its pid files, whatever happened.
  for d in slurmd slurmctld munged; do
    if [ -s "$work/$d.pid" ]; then
      kill "$(cat "$work/$d.pid")" 2>/dev/null || true
    fi
  done
  sleep 1
  for d in slurmd slurmctld munged; do
    if [ -s "$work/$d.pid" ] && kill -0 "$(cat "$work/$d.pid")" 2>/dev/null; then
      kill -9 "$(cat "$work/$d.pid")" 2>/dev/null || true
    fi
  done
}
fail() {
  echo "slurm test FAILED: $*" >&2
  for f in "$work"/slurmctld.log "$work"/slurmd.log "$work"/munged.log; do
    [ -f "$f" ] && { echo "--- tail of $f" >&2; tail -n 20 "$f" >&2; }
  done
  exit 1
}
trap stop EXIT

# munge: a fresh key, socket and state under $work.
mkdir -p "$work/munge"
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
  --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munge/seed"
for _ in $(seq 50); do [ -S "$work/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$work/munge/munge.socket" ] || fail "munged did not start"

mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=reentry-test
SlurmctldHost=${host}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${work}/munge/munge.socket
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=${work}/state
SlurmdSpoolDir=${work}/spool
SlurmctldPidFile=${work}/slurmctld.pid
SlurmdPidFile=${work}/slurmd.pid
SlurmctldLogFile=${work}/slurmctld.log
SlurmdLogFile=${work}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
KillWait=5
NodeName=${host} CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=${host} Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
  state=$(sinfo -h -n "$host" -o %t 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 1
done
[ "${state:-}" = idle ] || fail "the node did not become idle (state '${state:-none}')"
echo "slurm test: Slurm $(sinfo -V | cut -d' ' -f2) up on ${host} ($(nproc) CPUs), work dir ${work}"

# Wait until none of the given jobs is queued or running (bounded).
wait_jobs() {
  local limit=$1
  shift
  local t=0
  while [ -n "$(squeue -h -j "$(IFS=,; echo "$*")" 2>/dev/null)" ]; do
    sleep 2
    t=$((t + 2))
    [ "$t" -lt "$limit" ] || fail "jobs $* still queued or running after ${limit} s"
  done
}

export REENTRY="$bin"
# --- 1. the CI campaign in 3 array tasks, with the follow-up job
out1="$work/ci"
ids=$(campaigns/slurm/submit.sh campaigns/ci_coefficient_error.toml "$out1" 3 2 0.2)
echo "slurm test: $ids"
array=$(echo "$ids" | awk '{print $2}')
finish=$(echo "$ids" | awk '{print $NF}')
wait_jobs 900 "$array" "$finish"
ls "$out1"/logs
for k in 0 1 2; do
  grep -q "runs in shard ${k}/3" "$out1/logs/task-${array}_${k}.log" \
    || fail "task ${k} did not finish: $(cat "$out1/logs/task-${array}_${k}.log")"
done
grep -q "check passed" "$out1"/logs/finish-"${finish}".log \
  || fail "the follow-up job did not pass: $(cat "$out1"/logs/finish-"${finish}".log)"
"$bin" run campaigns/ci_coefficient_error.toml --out "$work/ci_single" >/dev/null
python3 tests/slurm/same_rows.py "$out1" "$work/ci_single" || fail "array dataset differs from the single-machine run"

# --- 2. a task cancelled mid-way, then re-submitted alone
camp2="$work/thirty.toml"
sed -e 's/^runs = 8/runs = 30/' -e 's/^name = "ci_coefficient_error"/name = "slurm_resume"/' \
  campaigns/ci_coefficient_error.toml > "$camp2"
printf '\n[output]\npart_runs = 1\n' >> "$camp2"
out2="$work/resume"
"$bin" run "$camp2" --out "$work/resume_single" >/dev/null &
single=$!
mkdir -p "$out2/logs"
array2=$(sbatch --parsable --array=0-2 --output="$out2/logs/task-%A_%a.log" \
  campaigns/slurm/campaign.sbatch "$camp2" "$out2" 3)
array2=${array2%%;*}
t=0
until [ -e "$out2/part-1-of-3-00000.parquet" ]; do
  sleep 0.05
  t=$((t + 1))
  [ "$t" -lt 6000 ] || fail "task 1 wrote no part within 300 s"
done
scancel "${array2}_1"
wait_jobs 600 "$array2"
parts=$(ls "$out2" | grep -c '^part-1-of-3-' || true)
[ "$parts" -lt 10 ] || fail "the cancel came too late: task 1 had written all 10 of its parts"
echo "slurm test: task 1 cancelled after ${parts} of its 10 runs"
if "$bin" check "$out2" --min-success 0 2> "$work/check.err"; then
  fail "reentry check passed on a dataset with an incomplete shard"
fi
grep -q "shard 1/3" "$work/check.err" || fail "reentry check did not name shard 1/3: $(cat "$work/check.err")"
echo "slurm test: check before re-submission: $(cat "$work/check.err")"
rerun=$(sbatch --parsable --array=1 --output="$out2/logs/task-%A_%a.log" \
  campaigns/slurm/campaign.sbatch "$camp2" "$out2" 3)
rerun=${rerun%%;*}
wait_jobs 600 "$rerun"
grep -q "${parts} already done" "$out2/logs/task-${rerun}_1.log" \
  || fail "the re-submitted task did not resume: $(cat "$out2/logs/task-${rerun}_1.log")"
wait "$single"
python3 tests/slurm/same_rows.py "$out2" "$work/resume_single" || fail "resumed dataset differs from the single-machine run"
"$bin" check "$out2" --min-success 0 || fail "reentry check failed on the completed dataset"
echo "slurm test passed"
stop
rm -rf "$work"
