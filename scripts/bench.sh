#!/usr/bin/env bash
# Runs the benchmarks and writes their JSON to ${BENCH_OUT:-out/bench}: projection (pinned to one
# core, the target is per core), Chamfer, simulator, and the engine at batch 1 (fast path, fp32 and
# bf16; the full plain-vs-fast table is `lidarcast-bench engine`, see docs/PERFORMANCE.md).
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
"$B/sim_bench" --benchmark_out="$OUT/sim.json" --benchmark_out_format=json
"${BUILD_DIR:-build}/tools/lidarcast-bench" engine --configs default,small --batches 1 --paths fast \
  --precisions fp32,bf16 --repeats 3 --json_out "$OUT/engine.json"
echo "JSON in $OUT"
