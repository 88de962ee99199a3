#!/usr/bin/env bash
# Trains the default model, models/fusion-hdl64e-64x2048.lcm, on the 12 real development drives
# (../shared/data, not in this repository: KITTI Odometry 00 frames 0-50, the first 10 scans of
# 01-10, the 22-scan KITTI raw city drive), after measuring it leave-one-drive-out against both
# baselines with the poses and with ICP. About 5-10 minutes on 2 cores. The selector is
# 20-24-16-4 (the widths that serve two sensors at 10 Hz here: docs/TRAINING.md) and keeps constant
# velocity's points in the first 4 predicted frames (chosen leave-one-drive-out) and answers
# windows slower than 0.3 m per frame (3 m/s at 10 Hz, the slow regime) with constant velocity's
# points alone; a --hidden, --constant_velocity_steps or --constant_velocity_below among the extra
# flags overrides them.
#   bash scripts/train_fusion.sh [OUT_MODEL] [OUT_DIR] [extra lidarcast-train-fusion flags]
set -euo pipefail
cd "$(dirname "$0")/.."
MODEL=${1:-models/fusion-hdl64e-64x2048.lcm}
OUT=${2:-out/fusion}
shift $(($# < 2 ? $# : 2))
DATA=${LIDARCAST_REAL_DATA:-../shared/data}
REAL=${LIDARCAST_REAL_UNPACKED:-out/real-drives}
bash "$DATA/unpack.sh" "$REAL" >/dev/null
drives="00=$DATA/kitti_odometry_00_0-50/sequences/00"
for s in 01 02 03 04 05 06 07 08 09 10; do
  drives="$drives,$s=$REAL/kitti_odometry_01-10_first10/sequences/$s"
done
drives="$drives,raw=$REAL/kitti_raw_drive_22_frames/sequences/00"
B=${BUILD_DIR:-build}/tools
"$B/lidarcast-train-fusion" --drives "$drives" --sensor hdl64e --out "$MODEL" --out_dir "$OUT" \
  --data_note "12 real KITTI HDL-64E development drives (Odometry 00 frames 0-50, 01-10 frames 0-9, raw city drive 22 scans)" \
  --hidden 24,16 --constant_velocity_steps 4 --constant_velocity_below 0.3 "$@"
