#!/usr/bin/env bash
# The server's resident memory across a model-version swap: a repository with MODEL as version 1,
# the same file put in as version 2, SIGHUP, sampled every 0.1 s until version 1 is unloaded.
# Prints and writes out/swap_memory.json. Usage: scripts/swap_memory.sh [MODEL] [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
model=${1:-models/fusion-hdl64e-64x2048.lcm}
build=${2:-build}
work=$(mktemp -d)
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
pid=""
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
mkdir -p "$work/repo/m/1"
cp "$model" "$work/repo/m/1/model.lcm"
"$build/server/lidarcast-server" --model_repository "$work/repo" --repository_poll_s 0 \
  --address "127.0.0.1:$port" --metrics_port 0 >"$work/server.log" 2>&1 &
pid=$!
for _ in $(seq 1 300); do
  "$build/client/lidarcast-client" --target "127.0.0.1:$port" --health >/dev/null 2>&1 && break
  sleep 0.2
done
rss() { awk '/VmRSS/ {print int($2 / 1024)}' "/proc/$pid/status"; }
before=$(rss)
mkdir -p "$work/repo/m/2"
cp "$model" "$work/repo/m/2/model.tmp" && mv "$work/repo/m/2/model.tmp" "$work/repo/m/2/model.lcm"
start=$(date +%s%N)
kill -HUP "$pid"
peak=$before
for _ in $(seq 1 600); do
  r=$(rss); [ "$r" -gt "$peak" ] && peak=$r
  info=$("$build/client/lidarcast-client" --target "127.0.0.1:$port" --info 2>/dev/null || true)
  grep -q "^  version: 1$" <<<"$info" || break
  sleep 0.1
done
tenths=$((($(date +%s%N) - start) / 100000000))
after=$(rss)
mkdir -p out
printf '{"model": "%s", "before_mb": %d, "peak_mb": %d, "after_mb": %d, "swap_seconds": %d.%d}\n' \
  "$model" "$before" "$peak" "$after" $((tenths / 10)) $((tenths % 10)) | tee out/swap_memory.json
