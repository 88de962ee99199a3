#!/usr/bin/env bash
# lidarcast-loadtest against the real server binary: the report's counts add up (every scan
# answered once), and an overloaded server answers with deadline misses or RESOURCE_EXHAUSTED
# instead of crashing; the C++ example of README.md runs. Usage: loadtest_test.sh BUILD_DIR
set -euo pipefail
build=$1
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  # The servers are not this shell's children (started in a subshell): poll until they drained.
  for p in "${pids[@]}"; do
    for _ in $(seq 1 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
  done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$work"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }

"$build/tools/lidarcast-model" init --network small --out "$work/small.lcm" > /dev/null
"$build/tools/lidarcast-sim" --out "$work/data" --sequences 00-01 --frames 30 --seed 5 \
  --sensor_height 16 --sensor_width 128 > "$work/sim.log" 2>&1
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# Prints "port metrics_port pid": it runs in a subshell, so the caller records the pid.
start_server() {  # name, extra flags...
  local name=$1; shift
  local port metrics pid
  port=$(free_port); metrics=$(free_port)
  "$build/server/lidarcast-server" --model "$work/small.lcm" --address "127.0.0.1:$port" \
    --metrics_address 127.0.0.1 --metrics_port "$metrics" --threads 1 "$@" \
    > "$work/$name.log" 2>&1 &
  pid=$!
  for _ in $(seq 1 100); do
    "$build/client/lidarcast-client" --target "127.0.0.1:$port" --health > /dev/null 2>&1 && break
    sleep 0.2
  done
  "$build/client/lidarcast-client" --target "127.0.0.1:$port" --health > /dev/null ||
    { kill "$pid" 2>/dev/null; fail "$name did not start"; }
  echo "$port $metrics $pid"
}

read -r port metrics pid < <(start_server normal)
pids+=("$pid")
"$build/client/lidarcast-loadtest" --target "127.0.0.1:$port" --dataset "$work/data" --sensors 2 \
  --rate 10 --duration_s 3 --warmup_s 1 --metrics_url "http://127.0.0.1:$metrics/metrics" \
  --json_out "$work/normal.json" > "$work/loadtest_normal.log" 2>&1 || fail "loadtest failed"
/usr/bin/python3 - "$work/normal.json" <<'PY' || fail "normal report"
import json, sys
r = json.load(open(sys.argv[1]))["runs"][0]
assert r["sent"] == r["answered"] > 0, r
assert r["unanswered"] == 0, r
assert r["predictions"] + r["warming_up"] + sum(r["errors"].values()) == r["answered"], r
assert r["warming_up"] == 2 * 4, r
assert r["predictions"] > 0 and not r["errors"], r
assert r["server"]["batches"] > 0, r
print("normal: sent", r["sent"], "predictions", r["predictions"], "p99 ms", r["latency"]["p99_ms"])
PY

# The C++ example of README.md: one prediction per scan once the window is full.
"$build/client/lidarcast-example-stream" "$work/data/sequences/00" "127.0.0.1:$port" \
  > "$work/example.log" 2>&1 || fail "the C++ example failed"
[ "$(grep -c '^scan [0-9]*: [0-9]* steps$' "$work/example.log")" -eq 26 ] ||
  fail "the C++ example: $(cat "$work/example.log")"

# A lossy link: a quarter of the scans lost in bursts; both gap policies answer every scan sent,
# fill turns gaps into predictions from filled windows, rewarm into warm-ups.
for policy in rewarm fill; do
  "$build/client/lidarcast-loadtest" --target "127.0.0.1:$port" --dataset "$work/data" \
    --sensors 2 --rate 20 --duration_s 3 --warmup_s 0.5 --drop_rate 0.25 --drop_burst 2 \
    --gap_policy "$policy" --json_out "$work/drop_$policy.json" \
    > "$work/loadtest_drop_$policy.log" 2>&1 || fail "loadtest with drops ($policy) failed"
  /usr/bin/python3 - "$work/drop_$policy.json" "$policy" <<'PY' || fail "drop report ($policy)"
import json, sys
r = json.load(open(sys.argv[1]))["runs"][0]
policy = sys.argv[2]
assert r["gap_policy"] == policy, r
assert r["dropped"] > 0 and r["unanswered"] == 0 and not r["errors"], r
assert r["predictions_full_window"] + r["predictions_filled_window"] == r["predictions"], r
if policy == "fill":
    assert r["predictions_filled_window"] > 0, r
else:
    assert r["predictions_filled_window"] == 0 and r["rewarms_after_gap"] > 0, r
print("drops", policy, ": dropped", r["dropped"], "full", r["predictions_full_window"],
      "filled", r["predictions_filled_window"], "rewarms", r["rewarms_after_gap"])
PY
done

# lidarcast-client on a recorded drive over the same lossy link, closed loop: the Chamfer distance
# of predictions from windows of sent scans and from filled windows, each per step (constant
# velocity: the untrained test model predicts no points).
"$build/client/lidarcast-client" --target "127.0.0.1:$port" --sequence "$work/data/sequences/00" \
  --rate 0 --drop_rate 0.25 --gap_policy fill --predictor constant_velocity --sensor_id drive-fill \
  --json_out "$work/client_fill.json" \
  > "$work/client_fill.log" 2>&1 || fail "lidarcast-client with drops failed"
/usr/bin/python3 - "$work/client_fill.json" <<'PY' || fail "client drop report"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["dropped"] > 0 and r["predictions_filled_window"] > 0, r
for key in ("chamfer", "chamfer_filled_window"):
    steps = r[key]
    assert steps and all(v["samples"] > 0 and v["mean_m2"] >= 0 for v in steps.values()), (key, steps)
print("client drops: dropped", r["dropped"], "filled windows", r["predictions_filled_window"],
      "Chamfer step 1 full/filled", r["chamfer"]["1"]["mean_m2"],
      r["chamfer_filled_window"]["1"]["mean_m2"])
PY

# The HTML report of a short sweep: self-contained (nothing fetched), its charts and the budget.
"$build/client/lidarcast-loadtest" --target "127.0.0.1:$port" --dataset "$work/data" --sweep \
  --sweep_max 2 --duration_s 1.5 --warmup_s 0.5 --json_out "$work/sweep.json" \
  --report "$work/sweep_report" > "$work/loadtest_sweep.log" 2>&1 || fail "sweep with --report failed"
check_report() {  # report folder, texts that must be in it...
  /usr/bin/python3 - "$@" <<'PY'
import re, sys
html = open(sys.argv[1] + "/index.html").read()
for text in sys.argv[2:]:
    assert text in html, "missing: " + text
assert html.count("<svg") >= 2, html.count("<svg")
assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html), "fetches something"
assert "<script" not in html and "<link" not in html
print("report", sys.argv[1], ":", len(html), "bytes,", html.count("<svg"), "charts")
PY
}
check_report "$work/sweep_report" "Latency against sensors" "Achieved against offered load" \
  "capacity: 2 sensors" "Latency over time" "Latency histogram" "budget 100 ms" || fail "sweep report"
if command -v chromium > /dev/null; then
  timeout 120 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars \
    --window-size=1000,2400 --screenshot="$work/sweep_report.png" \
    "file://$work/sweep_report/index.html" > "$work/chromium.log" 2>&1 || true
  size=$(stat -c %s "$work/sweep_report.png" 2> /dev/null || echo 0)
  [ "$size" -gt 30000 ] || { cat "$work/chromium.log"; fail "the report's screenshot is $size bytes"; }
  echo "report screenshot: $size bytes"
else
  echo "chromium not installed (scripts/setup.sh --all): the report's screenshot is skipped"
fi

# Overload: a one-window queue, batches of one and a short per-scan timeout, 24 sensors at 50 Hz.
read -r port metrics pid < <(start_server overloaded --max_queue_size 1 --max_batch_size 1 \
  --stream_scan_timeout_ms 20)
pids+=("$pid")
"$build/client/lidarcast-loadtest" --target "127.0.0.1:$port" --dataset "$work/data" --sensors 24 \
  --rate 50 --duration_s 3 --warmup_s 0.5 --json_out "$work/overload.json" \
  --report "$work/overload_report" > "$work/loadtest_overload.log" 2>&1 ||
  fail "overload loadtest failed"
/usr/bin/python3 - "$work/overload.json" <<'PY' || fail "overload report"
import json, sys
r = json.load(open(sys.argv[1]))["runs"][0]
assert r["unanswered"] == 0, r
refused = r["errors"].get("RESOURCE_EXHAUSTED", 0) + r["errors"].get("DEADLINE_EXCEEDED", 0)
assert refused > 0, r
assert set(r["errors"]) <= {"RESOURCE_EXHAUSTED", "DEADLINE_EXCEEDED"}, r
print("overload: sent", r["sent"], "errors", r["errors"])
PY
check_report "$work/overload_report" "errors." "Errors by code over time" "RESOURCE_EXHAUSTED" ||
  fail "overload report"
"$build/client/lidarcast-client" --target "127.0.0.1:$port" --health > /dev/null || fail "overloaded server died"

# The Grafana dashboard against this server's /metrics (it has served predictions, refused and
# dropped work): every panel's metrics and labels exist. A renamed metric or label must fail it.
src=$(cd "$(dirname "$0")/../.." && pwd)
curl_metrics() { /usr/bin/python3 -c 'import sys, urllib.request; sys.stdout.write(urllib.request.urlopen(sys.argv[1], timeout=10).read().decode())' "$1"; }
curl_metrics "http://127.0.0.1:$metrics/metrics" > "$work/metrics.txt" || fail "scrape"
/usr/bin/python3 "$src/tests/integration/dashboard_check.py" "$src/deploy/grafana/dashboards" \
  "$work/metrics.txt" || fail "the dashboard queries metrics the server does not export"
mkdir -p "$work/renamed_metric" "$work/renamed_label"
sed 's/lidarcast_batch_size_sum/lidarcast_batch_sizes_sum/g' \
  "$src/deploy/grafana/dashboards/lidarcast.json" > "$work/renamed_metric/d.json"
sed 's/rpc=~/method=~/g' "$src/deploy/grafana/dashboards/lidarcast.json" > "$work/renamed_label/d.json"
for broken in renamed_metric renamed_label; do
  if /usr/bin/python3 "$src/tests/integration/dashboard_check.py" "$work/$broken" \
    "$work/metrics.txt" > "$work/$broken.log"; then
    fail "dashboard_check passed a dashboard with a $broken"
  fi
done
echo "loadtest integration: OK"
