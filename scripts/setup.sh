#!/usr/bin/env bash
# Installs the Debian 12 packages lidarcast builds and tests with. Idempotent: when everything is
# there it only checks (about a second). Runs as root or through sudo.
set -euo pipefail

# What the service's binaries need to build (the container image's build stage installs only these:
# `scripts/setup.sh --image`).
BUILD_PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libtorch-dev            # the network, tensors (LibTorch 1.13, CPU)
  libdnnl-dev             # the CPU network as one oneDNN graph (oneDNN 2.6, the library LibTorch runs on)
  ocl-icd-opencl-dev      # only because libdnnl-dev's CMake config requires OpenCL's (its GPU runtime)
  libeigen3-dev           # small fixed-size geometry (points, poses)
  libabsl-dev             # absl::Status, strings, command-line flags
  nlohmann-json3-dev      # JSON configs and machine-readable reports
  libnanoflann-dev        # KD-tree for exact Chamfer distance and ICP
  liblzf-dev              # PCD files' binary_compressed data (LZF)
  libpng-dev              # PNG pictures of range images and clouds
  libcairo2-dev           # the text of the pictures (legends, scales, titles)
  libembree-dev           # ray casting in the LiDAR simulator and the ray-tracing prior (Embree 3)
  libgrpc++-dev protobuf-compiler protobuf-compiler-grpc  # the service API (gRPC 1.51)
  prometheus-cpp-dev      # the server's /metrics endpoint
)
# What the tests, benchmarks and tools need besides.
TEST_PACKAGES=(
  ccache git
  haproxy prometheus      # the multi-replica test (tests/integration/multi_replica.sh)
  openssl                 # certificates for the TLS test (tests/integration/tls_test.sh)
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev dpkg-dev  # scripts/sanitize.sh and scripts/fuzz.sh (ASAN, TSAN, libFuzzer)
  python3 python3-numpy   # the reference-projection check (tests/reference)
  python3-torch           # tools/convert_checkpoint.py and the reference-model import test
  python3-grpcio python3-protobuf python3-venv  # the Python client (client/python) and its test
  # ROS 1 bags for the tools (lidarcast/drive; optional at build: without them the tools read
  # KITTI, PCD and PLY) and for the Python client's lidarcast.drives
  librosbag-storage-dev libsensor-msgs-dev libnav-msgs-dev libtf2-msgs-dev python3-rosbag
  python3-sensor-msgs python3-tf2-msgs python3-geometry-msgs  # the drive test writes bags
  # The ROS 1 node lidarcast-ros (optional at build: without them the rest builds as before) and
  # its tests: roscore, rosbag play, rosnode and rospy (ros-core), diagnostics' messages
  libroscpp-dev libtf2-ros-dev libdiagnostic-msgs-dev ros-core python3-rospy python3-diagnostic-msgs
  python3-nav-msgs        # the node's test writes nav_msgs/Odometry
)
# Only for `scripts/test.sh --all` (tests/integration/container_test.sh, the HTML report check)
# and the RViz picture of docs/ROS.md.
EXTRA_PACKAGES=(
  buildah podman debootstrap  # building and running the container image without a registry
  chromium                    # headless screenshots of the load test's HTML report
  rviz xvfb imagemagick       # docs/ROS.md's RViz picture (scripts/ros_rviz_picture.sh)
)

case "${1:-}" in
  --image) PACKAGES=("${BUILD_PACKAGES[@]}") ;;
  --all) PACKAGES=("${BUILD_PACKAGES[@]}" "${TEST_PACKAGES[@]}" "${EXTRA_PACKAGES[@]}") ;;
  "") PACKAGES=("${BUILD_PACKAGES[@]}" "${TEST_PACKAGES[@]}") ;;
  *) echo "usage: setup.sh [--image|--all]" >&2; exit 2 ;;
esac

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
