#!/usr/bin/env bash
# A new version of the shipped default (the fusion model at 64 x 2048) rolled out while sensors
# stream to the server at 10 Hz with poses: version 1 serves from a model repository, version 2
# is copied in and announced with SIGHUP; its load and warm-up run in the background. Checks: the
# server moves to version 2; no error, no unanswered scan, no gap and no re-warmed session on any
# sensor; version 2 computed predictions. Usage: rolling_update_default.sh BUILD_DIR [SENSORS]
set -euo pipefail
build=$(cd "$1" && pwd)
sensors=${2:-2}
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/replicas_lib.sh"
default="$root/models/fusion-hdl64e-64x2048.lcm"
[ -f "$default" ] || { echo "no shipped default at $default: skip"; exit 77; }

mkdir -p "$work/repo/fusion/1"
cp "$default" "$work/repo/fusion/1/model.lcm"
"$build/tools/lidarcast-sim" --out "$work/data" --sequences 00-01 --frames 30 --seed 8 \
  >"$work/sim.log" 2>&1
port=$(free_port); mport=$(free_port)
"$build/server/lidarcast-server" --model_repository "$work/repo" --repository_poll_s 0 \
  --address "127.0.0.1:$port" --metrics_address 127.0.0.1 --metrics_port "$mport" \
  >"$work/server.log" 2>&1 &
server=$!
pids+=($server)
wait_health "127.0.0.1:$port" || fail "the server did not start"

"$build/client/lidarcast-loadtest" --target "127.0.0.1:$port" --dataset "$work/data" \
  --sensors "$sensors" --rate 10 --duration_s 14 --warmup_s 2 --frames_per_sensor 30 \
  --encoding range --json_out "$work/report.json" >"$work/loadtest.log" 2>&1 &
load=$!
pids+=($load)
sleep 5
mkdir -p "$work/repo/fusion/2"
cp "$default" "$work/repo/fusion/2/model.tmp"
mv "$work/repo/fusion/2/model.tmp" "$work/repo/fusion/2/model.lcm"  # appears whole
kill -HUP "$server"
swapped=""
for _ in $(seq 1 80); do
  if "$build/client/lidarcast-client" --target "127.0.0.1:$port" --info 2>/dev/null |
    tr -d '\n' | grep -Eq 'versions \{[^}]*version: 2[^}]*MODEL_VERSION_READY[^}]*is_default: true'; then
    swapped=1
    break
  fi
  sleep 0.1
done
[ -n "$swapped" ] || fail "the server did not move to version 2"
wait "$load" || fail "the load test failed"

$PY - "$work/report.json" "$mport" <<'PY' || fail "checks"
import json, sys, urllib.request
run = json.load(open(sys.argv[1]))["runs"][0]
assert run["unanswered"] == 0, run
for s in run["per_sensor"]:
    assert s["errors"] == 0 and s["longest_gap"] == 0 and s["reconnects"] == 0, s
    assert s["predictions"] > 0, s
text = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[2]}/metrics", timeout=3).read().decode()
def value(prefix):
    return [float(l.split()[-1]) for l in text.splitlines() if l.startswith(prefix)]
rewarmed = value('lidarcast_scan_gaps_total{outcome="rewarmed"}')
v2 = value('lidarcast_model_predictions_total{model="fusion",version="2"}')
assert rewarmed == [0.0], rewarmed
assert v2 and v2[0] > 0, v2
assert run["rewarms_after_gap"] == 0, run
print(f"{len(run['per_sensor'])} sensors, p99 {run['latency']['p99_ms']:.1f} ms, "
      f"{sum(s['predictions'] for s in run['per_sensor'])} predictions, version 2 computed {v2[0]:.0f}")
PY
echo "rolling update of the default: OK"
