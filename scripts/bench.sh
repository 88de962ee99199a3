#!/usr/bin/env bash
# Runs the Google Benchmark targets and writes their JSON to ${BENCH_OUT:-out/bench}.
# Projection runs pinned to one core (the target is per core); Chamfer uses both.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
B="${BUILD_DIR:-build}/core/bench"
OUT=${BENCH_OUT:-out/bench}
mkdir -p "$OUT"
pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)
"${pin[@]}" "$B/projection_bench" --benchmark_out="$OUT/projection.json" --benchmark_out_format=json
"$B/chamfer_bench" --benchmark_out="$OUT/chamfer.json" --benchmark_out_format=json
echo "JSON in $OUT"
