#!/usr/bin/env bash
# Whole-sweep throughput of the `wmr` runner.
#
# Builds the release binary once, then runs
#   1. a benchmark sweep (default sweeps/bench.toml, or $1) with --threads 1 and
#      --threads 2, and prints the runs per second of each and the speed-up
#      2-thread / 1-thread, both measured in this invocation;
#   2. an engine-overhead sweep (default sweeps/overhead.toml, or $2: many very
#      short runs, so that the time is dominated by expansion, scheduling and the
#      Parquet output rather than by the simulations) the same way.
# Wall-clock time covers the whole `wmr sweep` process (expansion, validation,
# simulation, writing the table and the manifest); the row count is read from the
# manifest.json each run writes. Output goes to a temporary folder removed at exit.
#
# Usage (from the repository root):
#   scripts/bench_sweep.sh [BENCH_SWEEP.toml] [OVERHEAD_SWEEP.toml]
set -euo pipefail

bench_spec=${1:-sweeps/bench.toml}
overhead_spec=${2:-sweeps/overhead.toml}

for spec in "$bench_spec" "$overhead_spec"; do
    if [[ ! -f $spec ]]; then
        echo "bench_sweep: sweep file not found: $spec" >&2
        exit 1
    fi
done
if [[ ! -f Cargo.toml ]]; then
    echo "bench_sweep: run this from the repository root (no Cargo.toml in $PWD)" >&2
    exit 1
fi

echo "== build (cargo build --release)"
cargo build --release
wmr=${CARGO_TARGET_DIR:-target}/release/wmr
if [[ ! -x $wmr ]]; then
    echo "bench_sweep: binary not found after the build: $wmr" >&2
    exit 1
fi

cores=$(nproc 2>/dev/null || echo "?")
echo "== host: $(uname -n), $cores core(s); $("$wmr" --version 2>/dev/null || echo wmr)"
if [[ $cores =~ ^[0-9]+$ ]] && ((cores < 2)); then
    echo "   note: fewer than 2 cores, the 2-thread figures are not meaningful"
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/wmr-bench.XXXXXX")
trap 'rm -rf "$work"' EXIT

# Seconds since the epoch, with nanoseconds.
now() { date +%s.%N; }

# Reads an integer field of a pretty-printed manifest.json.
manifest_int() {
    local key=$1 file=$2 value
    value=$(sed -n "s/^ *\"$key\": *\([0-9][0-9]*\).*/\1/p" "$file" | head -n 1)
    if [[ -z $value ]]; then
        echo "bench_sweep: no \"$key\" in $file" >&2
        exit 1
    fi
    echo "$value"
}

# run_sweep SPEC THREADS LABEL: runs the sweep, prints its timing, and sets
# LAST_RATE (runs/s) for the caller.
LAST_RATE=0
run_sweep() {
    local spec=$1 threads=$2 label=$3
    local out="$work/${label// /-}-t$threads" start end rows elapsed
    start=$(now)
    "$wmr" sweep "$spec" --threads "$threads" --out "$out" --force --quiet
    end=$(now)
    rows=$(manifest_int rows "$out/manifest.json")
    elapsed=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.9f", b - a }')
    LAST_RATE=$(awk -v n="$rows" -v t="$elapsed" 'BEGIN { printf "%.9g", (t > 0 ? n / t : 0) }')
    printf '   threads %d: %6d runs in %8.3f s  -> %10.1f runs/s\n' "$threads" "$rows" "$elapsed" "$LAST_RATE"
    rm -rf "$out"
}

# bench SPEC LABEL: the sweep with 1 and 2 threads, and the speed-up.
bench() {
    local spec=$1 label=$2 rate1 rate2
    echo "== $label: $spec"
    run_sweep "$spec" 1 "$label"
    rate1=$LAST_RATE
    run_sweep "$spec" 2 "$label"
    rate2=$LAST_RATE
    awk -v a="$rate1" -v b="$rate2" 'BEGIN { printf "   speed-up 2 threads / 1 thread: %.2fx\n", (a > 0 ? b / a : 0) }'
}

bench "$bench_spec" "sweep"
bench "$overhead_spec" "engine overhead"
