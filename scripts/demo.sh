#!/usr/bin/env bash
# The main job on the shipped defaults, as far as it exists: simulate a drive, project simulated
# and real scans into range images and back, and write pictures of them to ${DEMO_OUT:-out/demo}.
# DEMO_FRAMES sets the length of the simulated drive (default 30 scans, 3 s at 10 Hz).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BIN="${BUILD_DIR:-build}/tools"
OUT=${DEMO_OUT:-out/demo}
mkdir -p "$OUT"

FRAMES=${DEMO_FRAMES:-30}
echo "== Simulated drive: $FRAMES HDL-64E scans through a procedural town (KITTI layout)"
"$BIN/lidarcast-sim" --out "$OUT/sim" --sequences 00 --frames "$FRAMES" --preset town --seed 1 \
  --render --agents
echo
echo "== A simulated scan into a 64 x 2048 range image and back"
"$BIN/lidarcast-project" --input "$OUT/sim/sequences/00/velodyne/000000.bin" --out_dir "$OUT/sim_project"
echo

echo "== The network on this machine: one forward of the default 64 x 2048 TCNet (random weights)"
"$BIN/lidarcast-bench" engine --configs default --batches 1 --paths fast --repeats 1 \
  --json_out "$OUT/engine_bench.json"
echo

KITTI=../shared/data/kitti_object_velodyne
if [ -d "$KITTI" ]; then
  echo "== Real KITTI frames (HDL-64E, cropped to the camera view) into 64 x 2048 range images"
  "$BIN/lidarcast-project" --input "$KITTI/000000.bin,$KITTI/000001.bin" --out_dir "$OUT/kitti" --ply
else
  echo "== $KITTI is not here (it sits beside the checkout in the dev workspace): skipping real frames"
fi
echo
echo "Pictures: $OUT/sim/sequences/00/render/ (every simulated frame), and $OUT/*/*_range.png"
echo "(range image) and *_bev.png (bird's-eye view: scan red, re-projection blue)"
