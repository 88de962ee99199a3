#!/usr/bin/env bash
# Splits the real development scans (../shared/data/kitti_odometry_00_0-50, not in this
# repository) once into KITTI-layout folders of symlinks: OUT/real_train (frames 0-30, which
# models may train on) and OUT/real_test (frames 31-50, 11 windows that are only measured).
#   bash scripts/real_dev_split.sh [OUT] [SOURCE]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/real}
SRC=${2:-../shared/data/kitti_odometry_00_0-50}
SEQ=$(cd "$SRC/sequences/00" && pwd)
[ -f "$SEQ/poses.txt" ] || { echo "real_dev_split: no $SRC/sequences/00/poses.txt" >&2; exit 1; }
split() {  # name first last
  local dir="$OUT/$1/sequences/00" j=0
  rm -rf "$OUT/$1" && mkdir -p "$dir/velodyne"
  cp "$SEQ/calib.txt" "$dir/"
  sed -n "$(($2 + 1)),$(($3 + 1))p" "$SEQ/poses.txt" > "$dir/poses.txt"
  sed -n "$(($2 + 1)),$(($3 + 1))p" "$SEQ/times.txt" > "$dir/times.txt"
  for i in $(seq "$2" "$3"); do
    ln -s "$SEQ/velodyne/$(printf %06d "$i").bin" "$dir/velodyne/$(printf %06d "$j").bin"
    j=$((j + 1))
  done
  echo "real_dev_split: $OUT/$1 = frames $2-$3 ($j scans)"
}
split real_train 0 30
split real_test 31 50
