#!/usr/bin/env bash
# A rolling model update across three lidarcast-server replicas behind the real HAProxy
# (deploy/haproxy/haproxy.cfg), each serving a model repository. lidarcast-loadtest drives 6
# sensors through the proxy; meanwhile version 2 is put in the repository and the replicas are
# told one after another (SIGHUP), each only once the one before serves version 2. Checks: no
# error, no lost answer, no gap (no session re-warmed) on any sensor; every replica ends serving
# version 2 with version 1 unloaded, and version 2 computed predictions on each; a broken
# version 3 is refused while version 2 serves on. Records each replica's resident memory before,
# during (two versions resident) and after its swap. Usage: rolling_update.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
command -v haproxy >/dev/null || { echo "haproxy not installed (scripts/setup.sh installs it): skip"; exit 77; }
source "$(dirname "$0")/replicas_lib.sh"
# "VERSION:STATE[*]" for each version a replica lists (* the default), e.g. "1:READY* 2:FAILED".
versions() {
  "$build/client/lidarcast-client" --target "$1" --info 2>/dev/null | $PY -c '
import re, sys
text, out = sys.stdin.read(), []
for block in re.findall(r"versions \{(.*?)\n\}", text, re.S):
    v = re.search(r"version: (\d+)", block).group(1)
    state = re.search(r"state: MODEL_VERSION_(\w+)", block).group(1)
    out.append(v + ":" + state + ("*" if "is_default: true" in block else ""))
print(" ".join(out))'
}
rss_mb() { awk '/VmRSS/ {print int($2 / 1024)}' "/proc/$1/status"; }

mkdir -p "$work/repo/small/1"
"$build/tools/lidarcast-model" init --network small --seed 1 --out "$work/repo/small/1/model.lcm" >/dev/null
"$build/tools/lidarcast-model" init --network small --seed 2 --out "$work/v2.lcm" >/dev/null
"$build/tools/lidarcast-sim" --out "$work/data" --sequences 00-02 --frames 40 --seed 8 \
  --sensor_height 16 --sensor_width 128 >"$work/sim.log" 2>&1

ports=(); metrics=(); server_pids=()
for i in 1 2 3; do
  p=$(free_port); m=$(free_port)
  "$build/server/lidarcast-server" --model_repository "$work/repo" --repository_poll_s 0 \
    --address "127.0.0.1:$p" --metrics_address 127.0.0.1 --metrics_port "$m" --threads 1 \
    >"$work/server$i.log" 2>&1 &
  pids+=($!); server_pids+=($!); ports+=("$p"); metrics+=("$m")
done
for i in 0 1 2; do wait_health "127.0.0.1:${ports[$i]}" || fail "replica $((i + 1)) did not start"; done
for i in 0 1 2; do
  [ "$(versions "127.0.0.1:${ports[$i]}")" = "1:READY*" ] || fail "replica $((i + 1)) does not serve version 1"
done

proxy_port=$(free_port)
LIDARCAST_PROXY_BIND="127.0.0.1:$proxy_port" LIDARCAST_REPLICA_1="127.0.0.1:${ports[0]}" \
LIDARCAST_REPLICA_2="127.0.0.1:${ports[1]}" LIDARCAST_REPLICA_3="127.0.0.1:${ports[2]}" \
  LIDARCAST_PROXY_PLAINTEXT=1 haproxy -db -f "$root/deploy/haproxy/haproxy.cfg" >"$work/haproxy.log" 2>&1 &
pids+=($!)
wait_health "127.0.0.1:$proxy_port" || fail "the proxy does not pass health checks through"

"$build/client/lidarcast-loadtest" --target "127.0.0.1:$proxy_port" --dataset "$work/data" \
  --sensors 6 --rate 10 --duration_s 12 --warmup_s 1 --frames_per_sensor 40 \
  --json_out "$work/report.json" >"$work/loadtest.log" 2>&1 &
load_pid=$!
pids+=($load_pid)
sleep 3
mkdir -p "$work/repo/small/2"
cp "$work/v2.lcm" "$work/repo/small/2/model.tmp"
mv "$work/repo/small/2/model.tmp" "$work/repo/small/2/model.lcm"  # appears whole
memory="["
for i in 0 1 2; do
  before=$(rss_mb "${server_pids[$i]}")
  kill -HUP "${server_pids[$i]}"
  peak=$before; swapped=""
  for _ in $(seq 1 100); do
    r=$(rss_mb "${server_pids[$i]}"); [ "$r" -gt "$peak" ] && peak=$r
    if [ "$(versions "127.0.0.1:${ports[$i]}")" = "2:READY*" ]; then swapped=1; break; fi
    sleep 0.1
  done
  [ -n "$swapped" ] || fail "replica $((i + 1)) did not move to version 2: $(versions "127.0.0.1:${ports[$i]}")"
  after=$(rss_mb "${server_pids[$i]}")
  echo "replica $((i + 1)): version 2 serving, version 1 unloaded; resident ${before} MB before, ${peak} MB at most during the swap, ${after} MB after"
  memory+="{\"replica\": $((i + 1)), \"before_mb\": $before, \"peak_mb\": $peak, \"after_mb\": $after},"
done
echo "${memory%,}]" >"$work/memory.json"
wait "$load_pid" || fail "the load test failed"

# A broken version is refused while version 2 serves on.
mkdir -p "$work/repo/small/3"
echo "not a model" >"$work/repo/small/3/model.lcm"
kill -HUP "${server_pids[0]}"
for _ in $(seq 1 50); do
  [ "$(versions "127.0.0.1:${ports[0]}")" = "2:READY* 3:FAILED" ] && break
  sleep 0.1
done
[ "$(versions "127.0.0.1:${ports[0]}")" = "2:READY* 3:FAILED" ] || fail "version 3: $(versions "127.0.0.1:${ports[0]}")"
grep -q '"event":"model_version_refused"' "$work/server1.log" || fail "the refusal is not logged"
"$build/client/lidarcast-client" --target "127.0.0.1:${ports[0]}" --sequence "$work/data/sequences/00" \
  --frames 8 --rate 0 --json_out "$work/after.json" >"$work/client.log" 2>&1 || fail "a stream after the refusal failed"

$PY - "$work/report.json" "$work/after.json" "${metrics[@]}" <<'PY' || fail "checks"
import json, sys, urllib.request
report = json.load(open(sys.argv[1]))["runs"][0]
after = json.load(open(sys.argv[2]))
assert report["unanswered"] == 0, report
for s in report["per_sensor"]:  # no error, no gap: no session lost or re-warmed by the update
    assert s["errors"] == 0 and s["longest_gap"] == 0 and s["predictions"] > 0, s
    assert s["reconnects"] == 0, s
print("sensors:", [(s["sensor"], s["predictions"], s["errors"], s["longest_gap"]) for s in report["per_sensor"]])
for port in sys.argv[3:]:
    text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=3).read().decode()
    v2 = [float(l.split()[-1]) for l in text.splitlines()
          if l.startswith('lidarcast_model_predictions_total{model="small",version="2"}')]
    resident = [float(l.split()[-1]) for l in text.splitlines()
                if l.startswith("lidarcast_model_versions_resident")]
    print(f"metrics :{port}: version 2 predictions {v2}, versions resident {resident}")
    assert v2 and v2[0] > 0, port
    assert resident == [1.0], resident
assert after["predictions"] == 4, after
PY
cat "$work/memory.json"
echo "rolling update: OK"
