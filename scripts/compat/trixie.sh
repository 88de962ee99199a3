#!/usr/bin/env bash
# Builds lidarcast against Debian 13's LibTorch 2.6 in a Debian 13 (trixie) chroot, cached under
# ${LIDARCAST_TRIXIE_ROOT:-~/.cache/lidarcast/trixie} (made by debootstrap on first use, with the
# build packages installed from Debian 13's registry). The project is copied in (git ls-files).
#   scripts/compat/trixie.sh             configure, build everything, run ctest
#   scripts/compat/trixie.sh --syntax    compile every source that includes LibTorch with
#                                        -fsyntax-only (minutes instead of a full build)
#   scripts/compat/trixie.sh --cuda-syntax
#       the same with LIDARCAST_WITH_CUDA=1 against Debian 13's CUDA LibTorch headers
#       (libtorch-cuda-dev, contrib) and CUDA 12.4's (nvidia-cuda-dev, non-free): about 940 MB of
#       .debs, fetched once and unpacked under /opt/cuda-headers in the chroot, not installed
#       (libtorch-cuda-dev conflicts with libtorch-dev, and nvidia-cudnn downloads from NVIDIA)
# Needs root and debootstrap.
set -euo pipefail
cd "$(dirname "$0")/../.."
mode=${1:-full}
[ "$(id -u)" -eq 0 ] || { echo "trixie.sh: needs root (chroot)" >&2; exit 1; }
command -v debootstrap > /dev/null || { echo "trixie.sh: debootstrap not installed" >&2; exit 1; }
chroot_dir=${LIDARCAST_TRIXIE_ROOT:-${XDG_CACHE_HOME:-$HOME/.cache}/lidarcast/trixie}
packages=(g++ cmake ninja-build pkgconf libtorch-dev libeigen3-dev libabsl-dev nlohmann-json3-dev
  libnanoflann-dev libpng-dev libcairo2-dev libembree-dev libgrpc++-dev protobuf-compiler
  protobuf-compiler-grpc prometheus-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev python3
  python3-yaml openssl)
mkdir -p "$(dirname "$chroot_dir")"
[ -d "$chroot_dir/usr" ] || debootstrap --variant=minbase trixie "$chroot_dir" http://deb.debian.org/debian
missing=()
for pkg in "${packages[@]}"; do
  chroot "$chroot_dir" dpkg-query -W -f='${Status}' "$pkg" 2> /dev/null | grep -q "install ok installed" ||
    missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  cp /etc/resolv.conf "$chroot_dir/etc/resolv.conf"
  chroot "$chroot_dir" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive chroot "$chroot_dir" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "trixie.sh: LibTorch $(chroot "$chroot_dir" dpkg-query -W -f='${Version}' libtorch-dev)"
rm -rf "$chroot_dir/src"
mkdir -p "$chroot_dir/src"
git ls-files -z | tar --null -T - -cf - | tar -C "$chroot_dir/src" -xf -

extra_flags=""
sources="core/lidarcast/*/*.cc cli/lidarcast/cli/*.cc tools/*.cc"
if [ "$mode" = --cuda-syntax ]; then
  headers=/opt/cuda-headers/usr/include
  if [ ! -f "$chroot_dir/opt/cuda-headers/.ready" ]; then
    grep -q contrib "$chroot_dir/etc/apt/sources.list" ||
      echo "deb http://deb.debian.org/debian trixie main contrib non-free" > "$chroot_dir/etc/apt/sources.list"
    chroot "$chroot_dir" apt-get update -qq
    mkdir -p "$chroot_dir/var/cache/cudadebs" "$chroot_dir/opt/cuda-headers"
    chroot "$chroot_dir" bash -c 'cd /var/cache/cudadebs && apt-get download -qq libtorch-cuda-dev \
      nvidia-cuda-dev libcu++-dev libcub-dev libthrust-dev'
    for deb in "$chroot_dir"/var/cache/cudadebs/*.deb; do dpkg-deb -x "$deb" "$chroot_dir/opt/cuda-headers"; done
    touch "$chroot_dir/opt/cuda-headers/.ready"
  fi
  echo "trixie.sh: CUDA headers $(ls "$chroot_dir"/var/cache/cudadebs | tr '\n' ' ')"
  extra_flags="-DLIDARCAST_WITH_CUDA=1 -I$headers -I$headers/torch/csrc/api/include -I/src/tests/common"
  sources="$sources tests/core/cuda_engine_test.cc"
  mode=--syntax
fi

if [ "$mode" = --syntax ]; then
  # Every core, CLI and tool source, with every library's include prefix on one path (the CMake
  # build gives each target only its own; here only the LibTorch API is checked), without
  # configuring the whole project (the server's need generated Protobuf headers: not checked).
  mkdir -p "$chroot_dir/src/include/lidarcast"
  for folder in "$chroot_dir"/src/core/lidarcast/* "$chroot_dir/src/cli/lidarcast/cli"; do
    ln -s "/src/${folder#"$chroot_dir"/src/}" "$chroot_dir/src/include/lidarcast/$(basename "$folder")"
  done
  cat > "$chroot_dir/src/syntax_one.sh" << ONE
#!/bin/bash
f=\$1
log=/tmp/syntax_\$(echo "\$f" | tr / _).log
if g++ -std=c++17 -fsyntax-only -DLIDARCAST_VERSION=\\"0\\" -DLIDARCAST_EMBREE_MAJOR=4 $extra_flags -I/src/include \
  -I/usr/include/torch/csrc/api/include -I/usr/include/embree3 -I/usr/include/eigen3 \
  "/src/\$f" > "\$log" 2>&1; then
  echo "ok      \$f"
else
  echo "FAILED  \$f"; grep -m 3 error "\$log"
fi
ONE
  chmod +x "$chroot_dir/src/syntax_one.sh"
  # shellcheck disable=SC2086  # the globs expand here
  (cd "$chroot_dir/src" && ls $sources) |
    xargs -P "$(nproc)" -n 1 chroot "$chroot_dir" /src/syntax_one.sh | tee /tmp/trixie_syntax.txt
  if grep -q FAILED /tmp/trixie_syntax.txt; then exit 1; fi
  exit 0
fi
# The tests read /proc (cpuinfo, meminfo, /dev/fd for process substitution).
mountpoint -q "$chroot_dir/proc" || mount -t proc proc "$chroot_dir/proc"
trap 'umount "$chroot_dir/proc" 2> /dev/null || true' EXIT
chroot "$chroot_dir" bash -c 'cd /src && cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release \
  && cmake --build build --parallel "$(nproc)" && cd build && ctest --output-on-failure --parallel "$(nproc)"'
