#!/usr/bin/env bash
# Runs on the GPU machine, as root, in the project root (issue 16): unpacks the Debian 12 .debs of
# scripts/gpu/prepare.sh into a private prefix (never over /), configures CMake against the
# machine's LibTorch (its PyTorch wheel's, or LIDARCAST_TORCH_PREFIX), builds the server, client,
# tools, benchmarks and tests, runs the core and server tests, then benchmarks the engine, load-tests
# the server and trains for a few minutes, and writes JSON and summary.md to --out. Every part has
# a time budget; what would pass it is skipped and the summary says so. The whole run is meant to
# end within 9 minutes.
#   scripts/gpu/run.sh [--out out/gpu] [--debs out/gpu-debs] [--train_minutes 2] [--cpu]
# --cpu: CPU LibTorch and tiny sizes, to try the unpacking, configuring and reporting on a machine
# without a GPU (a clean Debian 12 chroot with libtorch-dev; see docs/GPU.md).
set -uo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
# The load-test part runs as its own process (run.sh --loadtest ...), so that the part's time limit
# (timeout signals the whole process group) ends the server and the load generator with it.
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
loadtest() {  # name model extra-server-flags...
  local name=$1 model=$2
  shift 2
  local port metrics pid
  port=$(free_port)
  metrics=$(free_port)
  "$build/server/lidarcast-server" --model "$model" --address "127.0.0.1:$port" \
    --metrics_address 127.0.0.1 --metrics_port "$metrics" --device "$device" "$@" \
    > "$out/server_$name.log" 2>&1 &
  pid=$!
  # On CUDA the server autotunes and captures every padded batch size before it listens.
  for _ in $(seq 1 240); do
    "$build/client/lidarcast-client" --target "127.0.0.1:$port" --health > /dev/null 2>&1 && break
    sleep 0.5
  done
  "$build/client/lidarcast-loadtest" --target "127.0.0.1:$port" --dataset "$out/sim" --sweep \
    --sweep_max "$([ $cpu = 1 ] && echo 2 || echo 256)" --duration_s "$([ $cpu = 1 ] && echo 2 || echo 5)" \
    --warmup_s 1 --frames_per_sensor "$sim_frames" --encoding range \
    --metrics_url "http://127.0.0.1:$metrics/metrics" --json_out "$out/loadtest_$name.json" \
    --report "$out/loadtest_$name"
  local rc=$?
  kill -TERM "$pid" 2> /dev/null
  wait "$pid" 2> /dev/null
  return "$rc"
}
if [ "${1:-}" = --loadtest ]; then
  shift
  loadtest "$@"
  exit $?
fi

out=out/gpu
debs=out/gpu-debs
train_minutes=2
cpu=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --debs) debs=$2; shift 2 ;;
    --train_minutes) train_minutes=$2; shift 2 ;;
    --cpu) cpu=1; shift ;;
    -h | --help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "run.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
start_s=$(date +%s)
mkdir -p "$out"
out=$(cd "$out" && pwd)
summary=$out/summary.md
log=$out/run.log
: > "$log"
elapsed() { echo $(($(date +%s) - start_s)); }
note() { echo "$*" | tee -a "$summary"; }
step() { echo "== $* ($(elapsed) s)" | tee -a "$log"; }
# Runs a part with a time limit; records its status in parts.json's lines.
part() {  # name seconds command...
  local name=$1 limit=$2
  shift 2
  step "$name (limit ${limit} s)"
  local t0 rc
  t0=$(date +%s)
  timeout --signal=TERM --kill-after=10 "$limit" "$@" >> "$log" 2>&1
  rc=$?
  local took=$(($(date +%s) - t0))
  local status=ok
  [ "$rc" -eq 0 ] || status=failed
  [ "$rc" -eq 124 ] && status="stopped at its ${limit} s limit"
  echo "{\"part\": \"$name\", \"status\": \"$status\", \"rc\": $rc, \"seconds\": $took}" >> "$out/parts.jsonl"
  note "- $name: $status (${took} s)"
  return "$rc"
}
: > "$out/parts.jsonl"
{
  echo "# lidarcast on $(uname -n), $(date -u +%FT%TZ)"
  echo
  echo "Commit $(git -C "$root" rev-parse --short HEAD 2> /dev/null || echo unknown); mode $([ $cpu = 1 ] && echo cpu || echo cuda)."
  echo
} > "$summary"

# 1. The machine.
if [ "$cpu" = 0 ]; then
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$out/gpu.txt" 2>&1 ||
    echo "nvidia-smi failed" > "$out/gpu.txt"
  note "GPU: $(head -1 "$out/gpu.txt")"
fi
note "CPU: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo)"

# 2. The private prefix.
prefix=$root/out/gpu-prefix
step "unpacking $(ls "$debs"/*.deb 2> /dev/null | wc -l) packages into $prefix"
[ -f "$debs/MANIFEST" ] || { note "no $debs/MANIFEST: run scripts/gpu/prepare.sh first"; exit 1; }
rm -rf "$prefix"
mkdir -p "$prefix"
for deb in "$debs"/*.deb; do dpkg-deb -x "$deb" "$prefix" || { note "cannot unpack $deb"; exit 1; }; done
libdir=$prefix/usr/lib/x86_64-linux-gnu
export LD_LIBRARY_PATH=$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
export PATH=$prefix/usr/bin:$PATH

# 3. LibTorch.
torch_prefix=${LIDARCAST_TORCH_PREFIX:-}
if [ -z "$torch_prefix" ]; then
  torch_prefix=$(python3 -c 'import torch; print(torch.utils.cmake_prefix_path)' 2> /dev/null || true)
fi
torch_info=$(python3 -c 'import torch; print(torch.__version__, "cuda", torch.version.cuda, "cxx11abi", torch._C._GLIBCXX_USE_CXX11_ABI)' 2> /dev/null || echo "LibTorch from ${torch_prefix:-the system}")
note "LibTorch: $torch_info (CMake prefix ${torch_prefix:-system})"

# 4. Configure and build.
build=$root/build-gpu
jobs=$(nproc)
generator=()
command -v ninja > /dev/null && generator=(-G Ninja)
cmake_args=(-S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release
  "-DCMAKE_PREFIX_PATH=${torch_prefix:+$torch_prefix;}$prefix/usr;$libdir/cmake"
  "-DProtobuf_PROTOC_EXECUTABLE=$prefix/usr/bin/protoc"
  "-DCMAKE_EXE_LINKER_FLAGS=-L$libdir -Wl,-rpath-link,$libdir -Wl,-rpath,$libdir"
  "-DCMAKE_SHARED_LINKER_FLAGS=-L$libdir -Wl,-rpath-link,$libdir")
[ "$cpu" = 0 ] && cmake_args+=(-DCMAKE_CUDA_ARCHITECTURES=native)
part configure 120 cmake "${cmake_args[@]}" || { note "configure failed: see run.log"; exit 1; }
part build "${LIDARCAST_GPU_BUILD_LIMIT_S:-360}" cmake --build "$build" --parallel "$jobs" \
  --target lidarcast-server lidarcast-client lidarcast-loadtest lidarcast-bench lidarcast-sim \
  lidarcast-train lidarcast-model lidarcast_core_tests lidarcast_server_tests ||
  { note "build failed: see run.log"; exit 1; }

# 5. Tests, with CUDA visible.
part core_tests 90 "$build/tests/lidarcast_core_tests" --gtest_brief=1 \
  --gtest_output="json:$out/core_tests.json"
part server_tests 90 "$build/tests/lidarcast_server_tests" --gtest_brief=1 \
  --gtest_filter='-ServerProcess.Hostile*' --gtest_output="json:$out/server_tests.json"

# 6. The engine.
device=cuda
precisions=fp32,bf16,fp16
batches=1,2,4,8,16,32,64
configs="default"
[ "$cpu" = 1 ] && { device=cpu; precisions=fp32; batches=1,2; configs=small; }
# lidarcast-bench writes its JSON after every point: a part stopped at its limit keeps what ran.
part engine_bench_default 120 "$build/tools/lidarcast-bench" engine --device "$device" \
  --configs "$configs" --paths fast --precisions "$precisions" --batches "$batches" --repeats 5 \
  --cuda_graphs on,off --json_out "$out/engine_default.json"
part engine_bench_shipped 90 "$build/tools/lidarcast-bench" engine --device "$device" \
  --model "$root/models/tcnet-town-64x512.lcm" --paths fast \
  --precisions "$([ $cpu = 1 ] && echo fp32 || echo fp32,bf16,fp16)" \
  --batches "$([ $cpu = 1 ] && echo 1 || echo "$batches")" --repeats 5 --cuda_graphs on,off \
  --json_out "$out/engine_shipped.json"

# 7. The server under load, from the same machine.
sim_width=512
sim_frames=40
[ "$cpu" = 1 ] && sim_frames=12
part simulate 60 "$build/tools/lidarcast-sim" --out "$out/sim" --sequences 00-03 \
  --frames "$sim_frames" --seed 77 --sensor_width "$sim_width"
export build out device cpu sim_frames
part loadtest_shipped 150 bash "$root/scripts/gpu/run.sh" --loadtest shipped "$root/models/tcnet-town-64x512.lcm"
if [ "$cpu" = 0 ]; then
  "$build/tools/lidarcast-model" init --network default --out "$out/default-64x2048.lcm" >> "$log" 2>&1
  # The server's CUDA defaults: 2 engines (streams), batches up to 32, 1 ms batching delay.
  part loadtest_64x2048 150 bash "$root/scripts/gpu/run.sh" --loadtest full "$out/default-64x2048.lcm"
fi

# 8. Training for a fixed time.
train_s=$((train_minutes * 60))
left=$((540 - $(elapsed) - 30))
if [ "$left" -lt 90 ]; then
  note "- train: skipped, $left s left of the 9 minutes"
else
  [ "$train_s" -gt $((left - 60)) ] && train_s=$((left - 60))
  train_width=2048
  train_net=default
  [ "$cpu" = 1 ] && { train_width=128; train_net=small; }
  part simulate_train 60 "$build/tools/lidarcast-sim" --out "$out/train_sim" --sequences 00-01 \
    --frames "$([ $cpu = 1 ] && echo 12 || echo 60)" --seed 11 --sensor_width "$train_width" \
    $([ $cpu = 1 ] && echo --sensor_height 16)
  # --max_minutes stops it with a checkpoint and last.lcm; the part's limit is a backstop.
  part train $((train_s + 45)) "$build/tools/lidarcast-train" --dataset "$out/train_sim" --train 00 \
    --val 01 --network "$train_net" --sensor_width "$train_width" \
    $([ $cpu = 1 ] && echo --sensor_height 16) --device "$device" --out "$out/train" --epochs 1000 \
    --max_minutes "$(awk -v s="$train_s" 'BEGIN {print s / 60}')" --max_val_batches 4
  [ -f "$out/train/log.json" ] && cp "$out/train/log.json" "$out/train_log.json"
  note "- train: $(grep -E 'time limit reached|^done:|^interrupted' "$log" | tail -1)"
  ls "$out/train"/*.lcm > /dev/null 2>&1 && note "- trained model(s): $(ls "$out/train"/*.lcm | xargs -n1 basename | tr '\n' ' ')"
fi

# 9. The figures.
python3 - "$out" >> "$summary" << 'PY'
import json, os, sys
out = sys.argv[1]
def load(name):
    try:
        return json.load(open(os.path.join(out, name)))
    except (OSError, ValueError):
        return None
def table(title, header, rows):
    print(f"\n## {title}\n\n| " + " | ".join(header) + " |\n|" + " --- |" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")
for name in ("engine_default.json", "engine_shipped.json"):
    r = load(name)
    if r:
        table(name, ("config", "path", "precision", "batch", "ms per forward", "predictions/s"),
              [(str(p.get("config")), str(p.get("network_path")), str(p.get("precision")),
                str(p.get("batch")), f"{p.get('ms_per_forward', 0):.2f}",
                f"{p.get('predictions_per_s', 0):.1f}")
               for p in r.get("results", [])])
        errors = sorted({p["cuda_graph_error"] for p in r.get("results", []) if p.get("cuda_graph_error")})
        for e in errors:
            print(f"\nCUDA graph capture failed (those points ran eagerly): {e}")
        if not r.get("complete", True):
            print("\n(stopped at its time limit: the points above are those that ran)")
for name in ("loadtest_shipped.json", "loadtest_full.json"):
    r = load(name)
    if r:
        table(f"{name}: capacity {r.get('capacity_sensors')} sensors",
              ("sensors", "achieved /s", "p50 ms", "p99 ms"),
              [(str(run["sensors"]), f"{run['achieved_predictions_per_s']:.1f}",
                f"{run['latency']['p50_ms']:.1f}", f"{run['latency']['p99_ms']:.1f}")
               for run in r.get("runs", [])])
PY
note ""
note "Ended after $(elapsed) s."
