#!/usr/bin/env bash
# A 128-beam sensor at 128 x 2048 (simulated OS1-128, about 223,000 points a scan) streamed into
# a server serving a fusion model of that size, with the server's default message and memory
# limits: every scan is accepted and answered, in point and in range encoding, with and without
# poses, without a message-size error, and the server's resident memory stays under the bound.
# Scans go as fast as the server answers (RATE=10 streams at the sensor's 10 Hz instead, which
# needs the machine to itself). Usage: large_scan_test.sh BUILD_DIR [RSS_BOUND_MB]
set -euo pipefail
build=$(cd "$1" && pwd)
bound_mb=${2:-600}
source "$(dirname "$0")/replicas_lib.sh"
json() { $PY -c "import json, sys; d = json.load(open(sys.argv[1])); print(*[$1])" "$2"; }
sensor=(--sensor os1-128 --sensor_width 2048)

"$build/tools/lidarcast-sim" --out "$work/drives" --sequences 00-02 --frames 14 --seed 12 \
  "${sensor[@]}" >"$work/sim.log" 2>&1 || fail "simulating the drives"
points=$(json "int(d['sequences'][0]['points_mean'])" "$work/drives/sim_summary.json")
[ "$points" -ge 200000 ] || fail "only $points points a scan in the streamed drive"
echo "streamed drive: $points points a scan"
"$build/tools/lidarcast-train-fusion" "${sensor[@]}" --lodo=false --iterations 40 \
  --pixels_per_step 1000 --drives "a=$work/drives/sequences/01,b=$work/drives/sequences/02" \
  --out "$work/model.lcm" --out_dir "$work/train" >"$work/train.log" 2>&1 || fail "training"

port=$(free_port)
"$build/server/lidarcast-server" --model "$work/model.lcm" --address "127.0.0.1:$port" \
  --metrics_port 0 >"$work/server.log" 2>&1 &
server=$!
pids+=($server)
wait_health "127.0.0.1:$port" || fail "the server did not start"
rss_mb() { awk -v key="$1:" '$1 == key { print int($2 / 1024) }' "/proc/$server/status"; }
idle=$(rss_mb VmRSS)
drive="$work/drives/sequences/00"
for encoding in points range; do
  for poses in true false; do
    "$build/client/lidarcast-client" --target "127.0.0.1:$port" --sequence "$drive" --rate "${RATE:-0}" \
      --encoding "$encoding" --send_poses="$poses" --sensor_id "large-$encoding-$poses" \
      --json_out "$work/$encoding-$poses.json" >"$work/client-$encoding-$poses.log" 2>&1 ||
      fail "streaming ($encoding, poses $poses)"
    got=$(json "d['predictions'], len(d['errors']), len(d['sensor_mismatch'])" \
      "$work/$encoding-$poses.json")
    [ "$got" = "10 0 0" ] || fail "$encoding encoding, poses $poses: $got"
    echo "$encoding encoding, poses $poses: 10 answers, latency p50 $(json \
      "round(d['latency']['p50_ms'])" "$work/$encoding-$poses.json") ms"
  done
done
peak=$(rss_mb VmHWM)
after=$(rss_mb VmRSS)
echo "server resident memory: idle $idle MB, peak $peak MB, after $after MB (bound $bound_mb MB)"
[ "$peak" -lt "$bound_mb" ] || fail "peak resident memory $peak MB over $bound_mb MB"
echo "large scans ok"
