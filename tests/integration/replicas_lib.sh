# Shared by multi_replica.sh and rolling_update.sh (sourced after `build` is set): a work folder
# cleaned up on exit with every process in `pids`, failure with the logs, free ports, health waits.
PY=/usr/bin/python3
work=$(mktemp -d)
pids=()
cleanup() {
  [ -n "${KEEP_WORK:-}" ] && cp -r "$work" "$KEEP_WORK" 2>/dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$work"/*.log; do echo "== $f"; tail -15 "$f"; done; exit 1; }
free_port() { $PY -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
wait_health() {  # target
  for _ in $(seq 1 150); do
    "$build/client/lidarcast-client" --target "$1" --health >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  return 1
}
