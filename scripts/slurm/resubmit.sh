#!/usr/bin/env bash
# Submits again only the shards of a split sweep that did not complete (see
# docs/slurm.md): failed, cancelled, timed out, killed, or never started.
#
#   scripts/slurm/resubmit.sh OUT SBATCH_ARGUMENT...
#
# OUT is the sweep's output folder; the SBATCH_ARGUMENTs are those of the first
# submission, script and its arguments included, e.g.
#
#   scripts/slurm/resubmit.sh results/alpha --cpus-per-task=8 --time=02:00:00 \
#       scripts/slurm/wmr-array.sbatch sweeps/alpha.toml results/alpha
#
# It asks `wmr merge OUT --check` which shards to rerun (the line `rerun shards: I J of
# N`) and submits `sbatch --array=I,J` with WMR_SHARDS=N and WMR_SHARD_BASE=1 in the
# environment, so that array index I runs shard I/N; an --array among the arguments is
# dropped, an --export=LIST becomes --export=LIST,WMR_SHARDS=N,WMR_SHARD_BASE=1. Shards still running (their folder is locked) are left alone. Every task
# resumes its shard (--resume): nothing that finished is computed again.
# Environment: WMR, the wmr binary (default: wmr on PATH, else target/release/wmr).
# Exit status: 0 when submitted or nothing is left to do, 2 on bad input, else sbatch's.
set -euo pipefail

if [[ $# -lt 2 ]]; then
    echo "usage: resubmit.sh OUT SBATCH_ARGUMENT... (the arguments of the first sbatch, script included)" >&2
    exit 2
fi
out=$1
shift
if [[ -z ${WMR:-} ]]; then
    WMR=$(command -v wmr || echo target/release/wmr)
fi

set +e
report=$("$WMR" merge "$out" --check)
rc=$?
set -e
printf '%s\n' "$report"
case $rc in
    0)
        echo "resubmit: every shard of $out is complete; merge with: wmr merge $out"
        exit 0
        ;;
    1) ;;
    *)
        echo "resubmit: wmr merge --check failed (exit $rc); nothing submitted" >&2
        exit 2
        ;;
esac

line=$(grep -E '^rerun shards: [0-9 ]+ of [0-9]+$' <<<"$report" || true)
if [[ -z $line ]]; then
    echo "resubmit: no shard to rerun (the others are still running); nothing submitted"
    exit 0
fi
shards=${line#rerun shards: }
count=${shards##* of }
shards=${shards% of *}
array=${shards// /,}

# Drop the first submission's --array; fold its --export into ours.
args=()
export_list=ALL
skip=
script=
for a in "$@"; do
    # From the job script on, the arguments are the script's.
    if [[ -n $script ]]; then
        args+=("$a")
        continue
    fi
    case $skip in
        array) skip= ; continue ;;
        export) export_list=$a; skip= ; continue ;;
    esac
    case $a in
        --array=* | -a?*) ;;
        --array | -a) skip=array ;;
        --export=*) export_list=${a#--export=} ;;
        --export) skip=export ;;
        *)
            args+=("$a")
            [[ $a != -* && -f $a ]] && script=$a
            ;;
    esac
done
export_list="$export_list,WMR_SHARDS=$count,WMR_SHARD_BASE=1"

echo "resubmit: sbatch --array=$array --export=$export_list (shards $shards of $count) ${args[*]}"
sbatch --array="$array" --export="$export_list" "${args[@]}"
