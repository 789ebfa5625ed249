#!/usr/bin/env bash
# The Slurm workflow of docs/slurm.md on a real, single-node Slurm, from the repository
# root, as root (CI runs it from .ci/run after the tests and the smoke sweep):
#
# 1. installs Debian's slurm-wlm and munge when they are missing (apt-get);
# 2. starts munged, slurmctld and slurmd with a minimal configuration whose state, spool,
#    pid and log files are all in a scratch folder;
# 3. runs sweeps/smoke.toml as a job array of 4 tasks (--array=0-3, sbatch --wait),
#    merges it, and checks the table equals a single-process run of the same spec
#    (scripts/check_shards.py: same run ids and columns, identical values apart from
#    wall_time, status complete);
# 4. runs a slower variant (--set solver.duration=...) as --array=1-4, cancels one task
#    with scancel once its shard's journal holds a part, checks that wmr merge refuses
#    and names that shard, resubmits it with scripts/slurm/resubmit.sh, merges, and
#    checks the table is again exactly the single-process one.
#
# The daemons it started are stopped on exit, also on failure (by the pids in their pid
# files). Environment: WMR (default target/release/wmr), PYTHON (a Python with pyarrow,
# pandas and polars; default .venv/bin/python, else python3), KEEP=1 to keep the
# scratch folder.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/../.."
root=$PWD
started=$(date +%s)
export WMR=${WMR:-$root/target/release/wmr}
python=${PYTHON:-}
if [[ -z $python ]]; then
    if [[ -x $root/.venv/bin/python ]]; then python=$root/.venv/bin/python; else python=python3; fi
fi

say() { echo "--- [slurm $(($(date +%s) - started)) s] $*"; }
fail() {
    echo "slurm ci-test: FAILED: $*" >&2
    exit 1
}

[[ $(id -u) -eq 0 ]] || fail "must run as root (it installs packages and starts the Slurm daemons)"
[[ -x $WMR ]] || fail "$WMR: no wmr binary; run cargo build --release first"
"$python" -c 'import pyarrow, pandas, polars' 2>/dev/null ||
    fail "$python lacks pyarrow, pandas or polars (pip install -r scripts/requirements.txt), or set PYTHON"

missing=()
for tool in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if ((${#missing[@]})); then
    say "installing slurm-wlm and munge (missing: ${missing[*]})"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

scratch=$(mktemp -d /tmp/wmr-slurm-ci.XXXXXX)
mkdir -p "$scratch"/{munge,state,spool,logs}
chmod 700 "$scratch/munge"
host=$(hostname -s)
conf=$scratch/slurm.conf
export SLURM_CONF=$conf

stop_daemon() {
    local pidfile=$1 pid
    [[ -f $pidfile ]] || return 0
    pid=$(cat "$pidfile" 2>/dev/null || true)
    [[ $pid =~ ^[0-9]+$ ]] || return 0
    kill "$pid" 2>/dev/null || return 0
    for _ in $(seq 50); do
        kill -0 "$pid" 2>/dev/null || return 0
        sleep 0.1
    done
    kill -9 "$pid" 2>/dev/null || true
}

cleanup() {
    local rc=$?
    set +e
    if ((rc != 0)); then
        echo "--- slurm ci-test failed (exit $rc); logs in $scratch:" >&2
        for log in "$scratch"/slurmctld.log "$scratch"/slurmd.log "$scratch"/logs/*; do
            [[ -f $log ]] || continue
            echo "--- $log (last lines)" >&2
            tail -n 25 "$log" >&2
        done
    fi
    [[ -f $scratch/slurmctld.pid ]] && timeout 20 scancel --quiet --user=root 2>/dev/null
    stop_daemon "$scratch/slurmd.pid"
    stop_daemon "$scratch/slurmctld.pid"
    stop_daemon "$scratch/munge/munged.pid"
    if ((rc == 0)) && [[ ${KEEP:-0} != 1 ]]; then
        rm -rf "$scratch"
    else
        echo "slurm ci-test: scratch folder kept: $scratch" >&2
    fi
    exit "$rc"
}
trap cleanup EXIT

say "munged, slurmctld and slurmd on $host (scratch $scratch)"
mungekey --create --keyfile="$scratch/munge/munge.key" --force 2>/dev/null ||
    dd if=/dev/urandom of="$scratch/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$scratch/munge/munge.key"
munged --force --key-file="$scratch/munge/munge.key" --socket="$scratch/munge/munge.socket" \
    --pid-file="$scratch/munge/munged.pid" --log-file="$scratch/munge/munged.log" \
    --seed-file="$scratch/munge/munged.seed"

cat >"$conf" <<EOF
ClusterName=wmrci
SlurmctldHost=$host
AuthType=auth/munge
AuthInfo=socket=$scratch/munge/munge.socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldPidFile=$scratch/slurmctld.pid
SlurmdPidFile=$scratch/slurmd.pid
SlurmctldLogFile=$scratch/slurmctld.log
SlurmdLogFile=$scratch/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
KillWait=10
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$conf"
slurmd -f "$conf"
for _ in $(seq 60); do
    state=$(sinfo -h -N -o '%T' 2>/dev/null | head -1)
    [[ $state == idle ]] && break
    sleep 0.5
done
[[ $state == idle ]] || fail "the node is not idle after 30 s (sinfo: ${state:-nothing})"
say "$(sbatch --version), $(munged --version 2>&1 | head -1): node $host idle"

wait_for_part() { # SHARD_DIR: until its journal holds a part
    for _ in $(seq 600); do
        compgen -G "$1/.journal/part-*.parquet" >/dev/null && return 0
        sleep 0.1
    done
    fail "$1 has no journal part after a minute"
}

wait_for_end() { # JOB: until no task of the array is queued or running
    for _ in $(seq 600); do
        [[ -z $(squeue -h -j "$1" 2>/dev/null) ]] && return 0
        sleep 0.5
    done
    fail "array $1 still queued or running after 5 min"
}

resubmit() { # OUT SBATCH_ARGUMENT...: scripts/slurm/resubmit.sh, then wait for its array
    local output job
    output=$(scripts/slurm/resubmit.sh "$@") || fail "resubmit.sh failed: $output"
    grep "^resubmit: sbatch" <<<"$output"
    job=$(sed -n 's/^Submitted batch job \([0-9]*\).*/\1/p' <<<"$output")
    [[ -n $job ]] || fail "resubmit.sh submitted nothing: $output"
    wait_for_end "$job"
}

reference() { # OUT [--set ...]: the single-process run
    local out=$1
    shift
    "$WMR" sweep sweeps/smoke.toml --out "$out" --threads 2 --quiet "$@"
}

# --- 1. the smoke sweep as an array of 4 ---------------------------------------------
say "sbatch --wait --array=0-3: sweeps/smoke.toml in 4 shards"
array=$scratch/array
sbatch --wait --array=0-3 --cpus-per-task=1 --time=10 --job-name=wmr-smoke \
    --output="$scratch/logs/smoke-%A_%a.out" \
    scripts/slurm/wmr-array.sbatch sweeps/smoke.toml "$array" --durable-every 0.2 ||
    fail "the array job failed"
for i in 1 2 3 4; do
    [[ -f $array/shards/$i-of-4/runs.parquet ]] || fail "shard $i/4 wrote no table"
done
grep -h "^wmr-array: job" "$scratch"/logs/smoke-*.out
say "single-process reference run"
reference "$scratch/single"
say "the shard tables as one data set, then wmr merge"
"$python" scripts/check_shards.py "$array" --reference "$scratch/single/runs.parquet"
"$WMR" merge "$array"
"$python" scripts/check_shards.py "$array" --reference "$scratch/single/runs.parquet"

# --- 2. a task cancelled mid-run, resubmitted --------------------------------------------
slow=(--set solver.duration=600)
say "sbatch --array=1-4 of the slower variant (${slow[*]}); scancel of task 2 mid-run"
cancel=$scratch/cancel
submit=(--cpus-per-task=1 --time=10 --job-name=wmr-slow --output="$scratch/logs/slow-%A_%a.out"
    scripts/slurm/wmr-array.sbatch sweeps/smoke.toml "$cancel" "${slow[@]}" --durable-every 0.2)
job=$(sbatch --parsable --array=1-4 "${submit[@]}")
job=${job%%;*}
wait_for_part "$cancel/shards/2-of-4"
scancel "${job}_2"
say "cancelled ${job}_2 after its first durable part; waiting for the array to end"
wait_for_end "$job"
cat "$scratch"/logs/slow-"$job"_2.out
set +e
check=$("$WMR" merge "$cancel" --check)
rc=$?
set -e
echo "$check"
((rc == 1)) || fail "wmr merge --check exited $rc, expected 1 (incomplete)"
grep -qx "rerun shards: 2 of 4" <<<"$check" || fail "wmr merge --check does not ask to rerun shard 2 alone"
grep -q "shard 2/4 .* interrupted" <<<"$check" || fail "shard 2/4 is not reported interrupted"
if "$WMR" merge "$cancel" 2>"$scratch/refused.txt"; then
    fail "wmr merge merged an incomplete set"
fi
tail -n 1 "$scratch/refused.txt"
grep -q "rerun shard(s) 2/4" "$scratch/refused.txt" || fail "the refusal does not name shard 2/4"

say "scripts/slurm/resubmit.sh: only shard 2"
resubmit "$cancel" "${submit[@]}"
"$WMR" merge "$cancel" --check >/dev/null || fail "shard 2/4 is still not complete after the resubmission"
"$WMR" merge "$cancel"
say "single-process reference run of the slower variant"
reference "$scratch/single-slow" "${slow[@]}"
"$python" scripts/check_shards.py "$cancel" --reference "$scratch/single-slow/runs.parquet"

# --- 3. the time-limit warning ----------------------------------------------------------
# What --signal=B:USR1@120 does two minutes before a task's limit, sent at once: USR1 to
# the batch shell alone, which stops wmr with SIGTERM; the resubmitted task finishes.
say "sbatch --array=0-1; the time-limit warning (USR1 to the batch shell) to task 0 mid-run"
limit=$scratch/limit
warned=(--cpus-per-task=1 --time=10 --job-name=wmr-limit --output="$scratch/logs/limit-%A_%a.out"
    scripts/slurm/wmr-array.sbatch sweeps/smoke.toml "$limit" "${slow[@]}" --durable-every 0.2)
job=$(sbatch --parsable --array=0-1 "${warned[@]}")
job=${job%%;*}
wait_for_part "$limit/shards/1-of-2"
scancel --batch --signal=USR1 "${job}_0"
wait_for_end "$job"
grep -h "time limit near" "$scratch/logs/limit-${job}_0.out" || fail "task 0 did not see the time-limit warning"
grep -h "wmr exited with 130" "$scratch/logs/limit-${job}_0.out" || fail "wmr did not stop as interrupted"
resubmit "$limit" "${warned[@]}"
"$WMR" merge "$limit"
"$python" scripts/check_shards.py "$limit" --reference "$scratch/single-slow/runs.parquet"

say "passed"
