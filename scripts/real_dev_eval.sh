#!/usr/bin/env bash
# Measures a model and the baselines on the 12 real development drives (../shared/data, not in
# this repository) in one lidarcast-eval call, at the HDL-64E's full 64 x 2048, every window:
# OUT/poses (official poses where a drive has them) and OUT/icp (every motion by ICP). Each has
# table.md (per step and per drive), eval.json and windows.json.
#   bash scripts/real_dev_eval.sh MODEL OUT [extra lidarcast-eval flags]
# A model trained on these drives (the shipped default is) is measured in-sample here: its
# leave-one-drive-out figures come from scripts/train_fusion.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
MODEL=${1:?usage: real_dev_eval.sh MODEL OUT [flags]}
OUT=${2:?usage: real_dev_eval.sh MODEL OUT [flags]}
shift 2
DATA=${LIDARCAST_REAL_DATA:-../shared/data}
REAL=${LIDARCAST_REAL_UNPACKED:-out/real-drives}
bash "$DATA/unpack.sh" "$REAL" >/dev/null
roots="$DATA/kitti_odometry_00_0-50:00,$REAL/kitti_odometry_01-10_first10:01-10"
roots="$roots,$REAL/kitti_raw_drive_22_frames:00"
B=${BUILD_DIR:-build}/tools
for mode in poses icp; do
  flags=()
  [ "$mode" = icp ] && flags=(--icp)
  "$B/lidarcast-eval" --model "$MODEL" --dataset "$roots" --truth_resolution full --samples 1000 \
    --out_dir "$OUT/$mode" "${flags[@]}" "$@"
done
