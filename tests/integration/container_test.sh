#!/usr/bin/env bash
# Builds the Dockerfile as a user would and runs the image's server: the gRPC health check and one
# stream of predictions through the host's lidarcast-client from outside the container, then
# SIGTERM and exit 0. No image registry is needed: the base image debian:12 is made locally
# (debootstrap --variant=minbase bookworm, cached) and the image is built and run with buildah
# (--isolation chroot, vfs storage; `podman run` cannot set RLIMIT_NOFILE here). Needs root,
# buildah, debootstrap and the host build's lidarcast-client and lidarcast-sim; skips (exit 77)
# with the reason when one is missing. Writes the image's size and its cold start (start to
# SERVING) to $OUT_JSON (default out/container/container.json).
# Usage: tests/integration/container_test.sh [BUILD_DIR]   (about 10 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-${BUILD_DIR:-build}}
skip() { echo "container_test: $*: skip"; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "needs root (buildah's chroot isolation)"
for tool in buildah debootstrap; do
  command -v "$tool" > /dev/null || skip "$tool not installed (scripts/setup.sh --all installs it)"
done
for bin in client/lidarcast-client tools/lidarcast-sim; do
  [ -x "$build/$bin" ] || skip "$build/$bin not built (scripts/build.sh)"
done

cache=${LIDARCAST_CONTAINER_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/lidarcast}
out_json=${OUT_JSON:-out/container/container.json}
image=localhost/lidarcast:test
bah=(buildah --storage-driver vfs)
work=$(mktemp -d)
ctr=""
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill -KILL "$server_pid" 2> /dev/null
  [ -n "$ctr" ] && "${bah[@]}" rm "$ctr" > /dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; [ -f "$work/server.log" ] && tail -20 "$work/server.log"; exit 1; }

if ! "${bah[@]}" inspect --type image docker.io/library/debian:12 > /dev/null 2>&1; then
  tarball=$cache/bookworm-minbase.tar
  if [ ! -f "$tarball" ]; then
    echo "container_test: making the base image (debootstrap --variant=minbase bookworm)"
    mkdir -p "$cache"
    rootfs=$(mktemp -d "$cache/rootfs.XXXXXX")
    debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian > "$work/debootstrap.log" 2>&1 ||
      { tail -20 "$work/debootstrap.log"; rm -rf "$rootfs"; fail "debootstrap"; }
    rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
    tar -C "$rootfs" -cf "$tarball.part" . && mv "$tarball.part" "$tarball"
    rm -rf "$rootfs"
  fi
  base=$("${bah[@]}" from scratch)
  "${bah[@]}" add "$base" "$tarball" / > /dev/null
  "${bah[@]}" config --cmd /bin/bash "$base"
  "${bah[@]}" commit -q "$base" docker.io/library/debian:12 > /dev/null
  "${bah[@]}" rm "$base" > /dev/null
fi

echo "container_test: building the image (buildah bud, --format docker keeps the HEALTHCHECK)"
start=$(date +%s)
"${bah[@]}" bud --format docker --layers --isolation chroot --network host -t "$image" . \
  > "$work/build.log" 2>&1 || { tail -40 "$work/build.log"; fail "the image did not build"; }
build_s=$(($(date +%s) - start))
healthcheck=$("${bah[@]}" inspect --type image --format '{{.Docker.Config.Healthcheck}}' "$image")
[[ "$healthcheck" == *lidarcast-client* ]] || fail "the image has no HEALTHCHECK: $healthcheck"
user=$("${bah[@]}" inspect --type image --format '{{.Docker.Config.User}}' "$image")
[ "$user" = "10001:10001" ] || fail "the image runs as '$user', not 10001:10001"

free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
port=$(free_port)
metrics=$(free_port)
ctr=$("${bah[@]}" from "$image")
# The image's size: its files, unpacked (what a node's disk holds).
mnt=$("${bah[@]}" mount "$ctr")
size_bytes=$(du -sb "$mnt" | cut -f1)
# What is in it: the libraries copied from the build stage, the binaries, the model, the rest (the
# slimmed base image).
part() { du -sb "$mnt/$1" | cut -f1; }
libs_bytes=$(part usr/local/lib/lidarcast)
bin_bytes=$(part usr/local/bin)
model_bytes=$(part opt/lidarcast)
base_bytes=$((size_bytes - libs_bytes - bin_bytes - model_bytes))
largest_libs=$(cd "$mnt/usr/local/lib/lidarcast" && ls -S | sed -n 1,5p | while read -r f; do
  printf '"%s": %d, ' "$f" "$(stat -c %s "$f")"; done)
"${bah[@]}" umount "$ctr" > /dev/null
t0=$(date +%s.%N)
"${bah[@]}" run --isolation chroot --network host "$ctr" -- lidarcast-server \
  --model=/opt/lidarcast/models/fusion-hdl64e-64x2048.lcm --address="127.0.0.1:$port" \
  --metrics_address=127.0.0.1 --metrics_port="$metrics" > "$work/server.log" 2>&1 &
run_pid=$!
serving=""
for _ in $(seq 1 600); do
  if "$build/client/lidarcast-client" --target "127.0.0.1:$port" --health > /dev/null 2>&1; then
    serving=$(date +%s.%N)
    break
  fi
  kill -0 "$run_pid" 2> /dev/null || fail "the container's server exited"
  sleep 0.1
done
[ -n "$serving" ] || fail "no SERVING within 60 s"
cold_start_s=$(/usr/bin/python3 -c "print(round($serving - $t0, 2))")
server_pid=$(pgrep -f -n "lidarcast-server --model=/opt/lidarcast/models/fusion-hdl64e-64x2048.lcm --address=127.0.0.1:$port")
[ -n "$server_pid" ] || fail "cannot find the container's server process"
[ "$(stat -c %u "/proc/$server_pid")" = 10001 ] || fail "the server does not run as uid 10001"

"$build/tools/lidarcast-sim" --out "$work/data" --sequences 00 --frames 8 --seed 3 \
  --sensor_width 512 > "$work/sim.log" 2>&1 || fail "lidarcast-sim"
"$build/client/lidarcast-client" --target "127.0.0.1:$port" --sequence "$work/data/sequences/00" \
  --frames 8 --rate 0 --json_out "$work/client.json" > "$work/client.log" 2>&1 ||
  { cat "$work/client.log"; fail "lidarcast-client against the container"; }
predictions=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["predictions"])' "$work/client.json")
[ "$predictions" -ge 1 ] || fail "no prediction from the container: $(cat "$work/client.json")"

kill -TERM "$server_pid"
rc=0
wait "$run_pid" || rc=$?
server_pid=""
[ "$rc" -eq 0 ] || fail "the server exited with $rc after SIGTERM"
grep -q '"event":"stopped"' "$work/server.log" || fail "no 'stopped' in the server's log"

mkdir -p "$(dirname "$out_json")"
cat > "$out_json" << EOF
{"image": "$image", "size_bytes": $size_bytes, "size_mb": $((size_bytes / 1000000)),
 "contents_mb": {"libraries": $((libs_bytes / 1000000)), "binaries": $((bin_bytes / 1000000)),
                 "model": $((model_bytes / 1000000)), "base": $((base_bytes / 1000000))},
 "largest_libraries_bytes": {${largest_libs%, }},
 "build_s": $build_s, "cold_start_s": $cold_start_s, "predictions": $predictions,
 "runner": "buildah run --isolation chroot", "date": "$(date -u +%FT%TZ)"}
EOF
echo "container_test: image $((size_bytes / 1000000)) MB, built in $build_s s, SERVING after" \
  "${cold_start_s} s, $predictions predictions, exit 0 on SIGTERM ($out_json)"
