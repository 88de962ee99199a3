#!/usr/bin/env bash
# Runs the benchmarks and writes their JSON to ${BENCH_OUT:-out/bench}: projection (pinned to one
# core, the target is per core), Chamfer, simulator, and the engine at batch 1 (the ATen fast path
# and the oneDNN graph, fp32 and bf16; the full table is `lidarcast-bench engine`, see
# docs/PERFORMANCE.md).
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
"${BUILD_DIR:-build}/tools/lidarcast-bench" engine --configs default,small --batches 1 --paths fast,onednn \
  --precisions fp32,bf16 --repeats 3 --json_out "$OUT/engine.json"
BUILD=${BUILD_DIR:-build}
"$BUILD/tools/lidarcast-bench" engine --model models/tcnet-town-64x512.lcm --batches 1,8 \
  --paths fast,onednn --json_out "$OUT/engine_shipped.json"
"$BUILD/server/lidarcast-server-bench" --model models/tcnet-town-64x512.lcm \
  --json_out "$OUT/server_shipped.json"
"$BUILD/server/lidarcast-server-bench" --network default --predictions 8 --concurrency 1,2 \
  --max_batch_size 2 --json_out "$OUT/server_64x2048.json"
# Capacity at 10 Hz: the shipped model on a local server, simulated 512-column drives.
"$BUILD/tools/lidarcast-sim" --out "$OUT/load_data" --sequences 00-03 --frames 40 --seed 77 \
  --sensor_width 512 >/dev/null
"$BUILD/server/lidarcast-server" --model models/tcnet-town-64x512.lcm --address 127.0.0.1:50091 \
  --metrics_address 127.0.0.1 --metrics_port 50092 2>"$OUT/server.log" &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 1 150); do
  "$BUILD/client/lidarcast-client" --target 127.0.0.1:50091 --health >/dev/null 2>&1 && break
  sleep 0.2
done
"$BUILD/client/lidarcast-loadtest" --target 127.0.0.1:50091 --dataset "$OUT/load_data" --sweep \
  --sweep_max 8 --duration_s 10 --warmup_s 2 --frames_per_sensor 40 --encoding range \
  --metrics_url http://127.0.0.1:50092/metrics --json_out "$OUT/capacity.json"
echo "JSON in $OUT"
