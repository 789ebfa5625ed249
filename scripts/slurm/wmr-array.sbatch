#!/usr/bin/env bash
# One shard of a wmr sweep per task of a Slurm job array (see docs/slurm.md).
#
#   sbatch --array=0-3 --cpus-per-task=8 --time=02:00:00 \
#       scripts/slurm/wmr-array.sbatch sweeps/alpha.toml results/alpha [WMR_SWEEP_OPTION...]
#
# Arguments (or the environment, for submissions without arguments):
#   SPEC  the sweep file                               (WMR_SPEC)
#   OUT   the output folder, shared by all the tasks   (WMR_OUT, default results/NAME)
#   any further arguments go to `wmr sweep`, e.g. --set solver.duration=60
# Environment:
#   WMR          the wmr binary (default: wmr on PATH, else target/release/wmr)
#   WMR_REQUEUE  1: a task stopped by the time-limit warning requeues itself
#
# Each task runs `wmr sweep SPEC --out OUT --resume`; wmr takes the task's shard from
# SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT (so --array=0-3
# and --array=1-4 both give shards 1/4 to 4/4), and its threads from the
# --cpus-per-task. With --resume a requeued or resubmitted task continues where it
# stopped and recomputes nothing that finished. scripts/slurm/resubmit.sh submits again
# only the shards that did not complete.
#
# Time limit: --signal=B:USR1@120 asks Slurm to warn this script two minutes before the
# limit; the script then stops wmr with SIGTERM, and wmr writes its finished runs (exit
# code 130) well before Slurm's own SIGTERM and SIGKILL. Without the warning, Slurm's
# SIGTERM at the limit reaches wmr directly, with the same effect within KillWait.
#
#SBATCH --job-name=wmr
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --signal=B:USR1@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=slurm-%x-%A_%a.out
set -uo pipefail

spec=${1:-${WMR_SPEC:-}}
out=${2:-${WMR_OUT:-}}
if [[ -z $spec ]]; then
    echo "wmr-array.sbatch: expected the sweep file as the first argument or in WMR_SPEC" >&2
    exit 2
fi
shift $(($# < 2 ? $# : 2))
if [[ -z ${WMR:-} ]]; then
    if command -v wmr >/dev/null 2>&1; then
        WMR=$(command -v wmr)
    else
        WMR=${SLURM_SUBMIT_DIR:-.}/target/release/wmr
    fi
fi
if [[ ! -x $WMR ]]; then
    echo "wmr-array.sbatch: $WMR: no wmr binary there; build it (cargo build --release) or set WMR" >&2
    exit 2
fi

args=(sweep "$spec" --resume)
[[ -n $out ]] && args+=(--out "$out")
[[ -n ${SLURM_CPUS_PER_TASK:-} ]] && args+=(--threads "$SLURM_CPUS_PER_TASK")
args+=("$@")

echo "wmr-array: job ${SLURM_ARRAY_JOB_ID:-?} task ${SLURM_ARRAY_TASK_ID:-?} on $(hostname -s), $(date -u +%FT%TZ): $WMR ${args[*]}"

# wmr runs in the background so that this shell can take signals while it runs.
"$WMR" "${args[@]}" &
pid=$!
warned=0
on_warning() {
    # Slurm's time-limit warning (--signal=B:USR1@...) goes to this shell only.
    warned=1
    echo "wmr-array: time limit near; stopping wmr (pid $pid) so that it keeps its finished runs"
    kill -TERM "$pid" 2>/dev/null
}
trap on_warning USR1
# Slurm signals every process of the job at the limit and on scancel: wmr gets its own
# SIGTERM, so this shell only waits (a second SIGTERM would make wmr exit at once).
trap 'echo "wmr-array: SIGTERM; waiting for wmr to stop"' TERM
trap 'kill -INT "$pid" 2>/dev/null' INT

# `wait` returns early when a trapped signal arrives: wait again until wmr has ended.
while true; do
    wait "$pid"
    rc=$?
    kill -0 "$pid" 2>/dev/null && continue
    if ((rc > 128)); then
        # Perhaps a signal cut the wait short just as wmr ended: collect its own status.
        wait "$pid" 2>/dev/null
        again=$?
        ((again != 127)) && rc=$again
    fi
    break
done

echo "wmr-array: wmr exited with $rc at $(date -u +%FT%TZ)"
if [[ $rc -eq 130 && $warned -eq 1 && ${WMR_REQUEUE:-0} == 1 && -n ${SLURM_ARRAY_JOB_ID:-} ]]; then
    echo "wmr-array: requeueing ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
    scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
fi
exit "$rc"
