#!/usr/bin/env bash
# The main job on the shipped defaults: lidarcast-server on the shipped model, a simulated drive
# (a town seed the model never saw) streamed through it at 10 Hz with the online Chamfer
# distance against the real future scans, the constant-velocity and ray-tracing baselines on the
# same drive for comparison, a load test that finds how many sensors this machine serves at
# 10 Hz, and pictures, all under ${DEMO_OUT:-out/demo}.
# The scans carry the drive's poses (as a vehicle's odometry would), so no method needs ICP.
#   DEMO_FRAMES   scans in the drive (default 60: 6 s at 10 Hz)
#   DEMO_PORT     gRPC port (default 50051; metrics on DEMO_PORT + 1)
#   DEMO_SENSORS  the most sensors the load test's sweep tries (default 8)
#   DEMO_RATE     scans per second streamed to the model (default 10; the client's online
#                 Chamfer distance shares the server's cores); the baselines and the load test
#                 get 10 Hz
#   DEMO_FULL=1   also time one forward of the paper's full 64 x 2048 network (random weights)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD=${BUILD_DIR:-build}
OUT=${DEMO_OUT:-out/demo}
FRAMES=${DEMO_FRAMES:-60}
PORT=${DEMO_PORT:-50051}
METRICS_PORT=$((PORT + 1))
MODEL=models/fusion-hdl64e-64x2048.lcm
BIN_SIM=$BUILD/tools/lidarcast-sim
rm -rf "$OUT" && mkdir -p "$OUT"

server_pid=
cleanup() { [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null && wait "$server_pid" 2>/dev/null || true; }
trap cleanup EXIT

echo "== The shipped model"
"$BUILD/tools/lidarcast-model" info "$MODEL"
echo

echo "== A simulated drive: $FRAMES HDL-64E scans at the sensor's full 64 x 2048 through a town"
echo "   (seed 900; the model was trained on real KITTI drives, never on a simulated one)"
"$BIN_SIM" --out "$OUT/sim" --sequences 00 --frames "$FRAMES" --preset town \
  --seed 900 --agents | tail -3
echo

echo "== lidarcast-server on $MODEL (gRPC :$PORT, metrics :$METRICS_PORT/metrics)"
"$BUILD/server/lidarcast-server" --model "$MODEL" --address "127.0.0.1:$PORT" \
  --metrics_address 127.0.0.1 --metrics_port "$METRICS_PORT" > "$OUT/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 1 150); do
  "$BUILD/client/lidarcast-client" --target "127.0.0.1:$PORT" --health >/dev/null 2>&1 && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$OUT/server.log"; exit 1; }
  sleep 0.2
done
"$BUILD/client/lidarcast-client" --target "127.0.0.1:$PORT" --health
echo

RATE=${DEMO_RATE:-10}
echo "== The drive streamed through the server at $RATE Hz (the model): per-step Chamfer distance"
echo "   (m^2) against the real future scans, and latencies"
"$BUILD/client/lidarcast-client" --target "127.0.0.1:$PORT" --sequence "$OUT/sim/sequences/00" \
  --rate "$RATE" --out "$OUT/predictions" --encoding range --bev_png "$OUT/bev_model" \
  --json_out "$OUT/client_model.json" 2>/dev/null
echo
echo "== The same drive, constant-velocity baseline (served by the same server)"
"$BUILD/client/lidarcast-client" --target "127.0.0.1:$PORT" --sequence "$OUT/sim/sequences/00" \
  --rate 10 --predictor constant_velocity --bev_png "$OUT/bev_cv" \
  --json_out "$OUT/client_cv.json" 2>/dev/null
echo
echo "== The same drive, ray-tracing baseline (one of the candidates the model chooses among)"
"$BUILD/client/lidarcast-client" --target "127.0.0.1:$PORT" --sequence "$OUT/sim/sequences/00" \
  --rate 10 --predictor ray_tracing --bev_png "$OUT/bev_rt" \
  --json_out "$OUT/client_rt.json" 2>/dev/null
echo

SENSORS=${DEMO_SENSORS:-8}
echo "== Open-loop load tests at 10 Hz, 5 s each, 1, 2, 4, ... up to $SENSORS sensors: how many"
echo "   sensors this machine serves with p99 <= 100 ms and no error (the loader on the same cores)"
"$BUILD/client/lidarcast-loadtest" --target "127.0.0.1:$PORT" --dataset "$OUT/sim" \
  --sweep --sweep_max "$SENSORS" --rate 10 --duration_s 5 --warmup_s 1 --frames_per_sensor 30 \
  --encoding range \
  --metrics_url "http://127.0.0.1:$METRICS_PORT/metrics" --json_out "$OUT/loadtest.json" \
  --report "$OUT/loadtest_report"
echo

echo "== Draining the server (SIGTERM)"
kill -TERM "$server_pid"
wait "$server_pid" && echo "server exited 0"
server_pid=
grep -E '"event":"(draining|stopped)"' "$OUT/server.log"
echo

if [ "${DEMO_FULL:-0}" = 1 ]; then
  echo "== The paper's full 64 x 2048 network on this machine (one forward, random weights)"
  "$BUILD/tools/lidarcast-bench" engine --configs default --batches 1 --paths fast --repeats 1 \
    --json_out "$OUT/engine_bench_64x2048.json"
  echo
fi

echo "Outputs in $OUT:"
echo "  bev_model_step1.png, bev_model_step5.png   prediction (blue) against the real scan (red)"
echo "  bev_cv_step*.png, bev_rt_step*.png         the same for constant velocity, ray tracing"
echo "  predictions/                               predicted clouds per frame and step (.bin)"
echo "  client_*.json, loadtest.json, server.log   machine-readable reports and the server's log"
