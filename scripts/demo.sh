#!/usr/bin/env bash
# The main job on the shipped defaults, as far as it exists: project scans into range images and
# back and write pictures of them to ${DEMO_OUT:-out/demo}.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BIN="${BUILD_DIR:-build}/tools"
OUT=${DEMO_OUT:-out/demo}
mkdir -p "$OUT"

KITTI=../shared/data/kitti_object_velodyne
if [ -d "$KITTI" ]; then
  echo "== Real KITTI frames (HDL-64E, cropped to the camera view) into 64 x 2048 range images"
  "$BIN/lidarcast-project" --input "$KITTI/000000.bin,$KITTI/000001.bin" --out_dir "$OUT/kitti" --ply
else
  echo "== $KITTI is not here (it sits beside the checkout in the dev workspace): skipping real frames"
fi
echo
echo "Pictures: $OUT/*/*_range.png (range image) and *_bev.png (bird's-eye view: scan red, re-projection blue)"
