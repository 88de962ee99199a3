#!/usr/bin/env bash
# Three lidarcast-server replicas behind the real HAProxy (deploy/haproxy/haproxy.cfg: consistent
# hash of the x-sensor-id header) and a real Prometheus scraping all three. lidarcast-loadtest
# drives 6 sensors through the proxy; in the middle the replica holding the most sessions is
# killed (SIGKILL). Checks: Prometheus scraped every replica; the sensors of the surviving
# replicas saw no errors and no gap; those of the killed one recovered within P frames through
# the client's re-warm. Loopback only, bounded waits, cleans up. Usage: multi_replica.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
command -v haproxy >/dev/null || { echo "haproxy not installed (scripts/setup.sh installs it): skip"; exit 77; }
command -v prometheus >/dev/null || { echo "prometheus not installed: skip"; exit 77; }
source "$(dirname "$0")/replicas_lib.sh"

"$build/tools/lidarcast-model" init --network small --out "$work/small.lcm" >/dev/null
"$build/tools/lidarcast-sim" --out "$work/data" --sequences 00-02 --frames 40 --seed 8 \
  --sensor_height 16 --sensor_width 128 >"$work/sim.log" 2>&1

ports=(); metrics=(); server_pids=()
for i in 1 2 3; do
  p=$(free_port); m=$(free_port)
  "$build/server/lidarcast-server" --model "$work/small.lcm" --address "127.0.0.1:$p" \
    --metrics_address 127.0.0.1 --metrics_port "$m" --threads 1 >"$work/server$i.log" 2>&1 &
  pids+=($!); server_pids+=($!); ports+=("$p"); metrics+=("$m")
done
for i in 0 1 2; do wait_health "127.0.0.1:${ports[$i]}" || fail "replica $((i + 1)) did not start"; done

prom_port=$(free_port)
cat >"$work/prometheus.yml" <<YAML
global: {scrape_interval: 1s}
scrape_configs:
  - job_name: lidarcast
    static_configs:
      - targets: ["127.0.0.1:${metrics[0]}", "127.0.0.1:${metrics[1]}", "127.0.0.1:${metrics[2]}"]
YAML
prometheus --config.file="$work/prometheus.yml" --storage.tsdb.path="$work/prom" \
  --web.listen-address="127.0.0.1:$prom_port" >"$work/prometheus.log" 2>&1 &
pids+=($!)

proxy_port=$(free_port)
LIDARCAST_PROXY_BIND="127.0.0.1:$proxy_port" LIDARCAST_REPLICA_1="127.0.0.1:${ports[0]}" \
LIDARCAST_REPLICA_2="127.0.0.1:${ports[1]}" LIDARCAST_REPLICA_3="127.0.0.1:${ports[2]}" \
  LIDARCAST_PROXY_PLAINTEXT=1 haproxy -db -f "$root/deploy/haproxy/haproxy.cfg" >"$work/haproxy.log" 2>&1 &
pids+=($!)
wait_health "127.0.0.1:$proxy_port" || fail "the proxy does not pass health checks through"
# Prometheus has scraped every replica before the load starts (on a loaded machine its first
# scrapes can come late, after the kill below).
$PY - "$prom_port" <<'PY' || fail "Prometheus did not scrape all three replicas within 30 s"
import json, sys, time, urllib.parse, urllib.request
query = urllib.parse.quote('up{job="lidarcast"}')
for _ in range(60):
    try:
        r = json.load(urllib.request.urlopen(
            f"http://127.0.0.1:{sys.argv[1]}/api/v1/query?query={query}", timeout=3))
        ups = [float(x["value"][1]) for x in r["data"]["result"]]
        if len(ups) == 3 and all(v == 1.0 for v in ups):
            sys.exit(0)
    except (OSError, ValueError, KeyError):  # not up yet, or no answer yet
        pass
    time.sleep(0.5)
sys.exit(1)
PY

"$build/client/lidarcast-loadtest" --target "127.0.0.1:$proxy_port" --dataset "$work/data" \
  --sensors 6 --rate 10 --duration_s 8 --warmup_s 1 --frames_per_sensor 40 \
  --json_out "$work/report.json" >"$work/loadtest.log" 2>&1 &
load_pid=$!
pids+=($load_pid)
sleep 5
# The replica with the most sessions goes.
victim=0; most=-1
for i in 0 1 2; do
  n=$($PY - "${metrics[$i]}" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=3).read().decode()
print(int(float([l.split()[-1] for l in text.splitlines() if l.startswith("lidarcast_active_sessions")][0])))
PY
)
  echo "replica $((i + 1)): $n sessions"
  if [ "$n" -gt "$most" ]; then most=$n; victim=$i; fi
done
[ "$most" -gt 0 ] || fail "no replica holds a session"
kill -9 "${server_pids[$victim]}"
echo "killed replica $((victim + 1)) with $most sessions"
wait "$load_pid" || fail "the load test failed"
sleep 2  # one more scrape round

$PY - "$work/report.json" "$most" "$prom_port" <<'PY' || fail "checks"
import json, sys, urllib.parse, urllib.request
report, killed_sessions, prom = json.load(open(sys.argv[1]))["runs"][0], int(sys.argv[2]), sys.argv[3]
P = 5
assert report["unanswered"] == 0, report
# The killed replica's sensors are those whose streams had to be re-opened.
moved = [s for s in report["per_sensor"] if s["reconnects"] > 0]
stayed = [s for s in report["per_sensor"] if s["reconnects"] == 0]
print("moved sensors (sensor, reconnects, errors, longest gap):",
      [(s["sensor"], s["reconnects"], s["errors"], s["longest_gap"]) for s in moved])
assert len(moved) == killed_sessions, (moved, killed_sessions)
for s in stayed:  # the surviving replicas' sensors: no error, no gap
    assert s["errors"] == 0 and s["longest_gap"] == 0 and s["predictions"] > 0, s
for s in moved:  # recovered within P frames through the re-warm
    assert s["longest_gap"] <= P, ("did not recover within P frames", s)
    assert s["predictions"] > 0, s
query = urllib.parse.quote('max_over_time(up{job="lidarcast"}[5m])')
r = json.load(urllib.request.urlopen(f"http://127.0.0.1:{prom}/api/v1/query?query={query}", timeout=5))
ups = {x["metric"]["instance"]: float(x["value"][1]) for x in r["data"]["result"]}
print("prometheus up (max over 5 min):", ups)
assert len(ups) == 3 and all(v == 1.0 for v in ups.values()), ups
PY
grep -q "capacity\|sensors" "$work/loadtest.log" || true
echo "multi-replica: OK"
