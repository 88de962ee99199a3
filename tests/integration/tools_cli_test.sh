#!/usr/bin/env bash
# The tools from the command line. lidarcast-model: init a small untrained model, simulate a short drive
# at its image size, fit its sensor back from the scans, predict from a folder of scans and from an
# .npy, write PLY clouds, and refuse bad input with an error instead of a crash.
set -euo pipefail
BIN=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
"$BIN/lidarcast-model" init --network small --out "$T/m.lcm" --seed 3
"$BIN/lidarcast-model" info "$T/m.lcm" --json_out "$T/info.json" | grep -q "parameters   70818"
grep -q '"past_frames": 5' "$T/info.json"
"$BIN/lidarcast-sim" --out "$T/sim" --frames 11 --sensor hdl64e --sensor_height 16 --sensor_width 128 >/dev/null 2>&1
"$BIN/lidarcast-model" predict "$T/m.lcm" --input "$T/sim/sequences/00/velodyne" --out "$T/p.npy" \
  --ply_dir "$T/ply" --horizon 7 | grep -q "(2, 7, 16, 128)"
test "$(ls "$T/ply" | wc -l)" -eq 7
head -c 200 "$T/ply/future_01.ply" | grep -q "format binary_little_endian"
# lidarcast-fit-sensor: the simulated drive's 16 x 128 geometry back from its scans.
"$BIN/lidarcast-fit-sensor" --dataset "$T/sim/sequences/00" --frames 5 --out "$T/fit.json" \
  --out_dir "$T/fit" >/dev/null 2>&1
grep -q '"height": 16' "$T/fit.json" && grep -q '"width": 128' "$T/fit.json"
grep -q '"fov_up_deg": 3.0' "$T/fit.json" && grep -q '"fov_down_deg": -25.0' "$T/fit.json"
test -s "$T/fit/range.png" && test -s "$T/fit/fit.json" && grep -q "keep a pixel" "$T/fit/fit.md"
# The prediction's first P frames as a window: an .npy input of the same shape.
PY=python3
[ -x /usr/bin/python3 ] && PY=/usr/bin/python3
if ! "$PY" -c "import numpy" 2>/dev/null; then echo "(NumPy missing: .npy input not checked)"; else
"$PY" - "$T" <<'PY'
import sys, numpy as np
t = sys.argv[1]
p = np.load(t + "/p.npy")
assert p.shape == (2, 7, 16, 128) and np.all(p[1] >= 0) and np.all(p[1] <= 1)
np.save(t + "/w.npy", p[0, :5].astype(np.float32))
PY
fi
if [ -f "$T/w.npy" ]; then "$BIN/lidarcast-model" predict "$T/m.lcm" --input "$T/w.npy" --out "$T/q.npy" >/dev/null; fi
# Bad input: clear errors, exit codes 1 or 2, never a signal.
set +e
"$BIN/lidarcast-model" predict "$T/m.lcm" --input "$T/info.json" --out "$T/x.npy" 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 -o $rc -eq 2 && grep -q "error" "$T/err"
set +e
"$BIN/lidarcast-model" info "$T/info.json" 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 -o $rc -eq 2
# The evaluation: the model and the three baselines on the simulated drive, table, JSON, pictures.
"$BIN/lidarcast-eval" --model "$T/m.lcm" --dataset "$T/sim" --sequences 00 --samples 2 \
  --out_dir "$T/eval" >/dev/null 2>&1
for f in table.md eval.json boxplot_chamfer.png bev_model.png strip_ray_tracing.png; do
  test -s "$T/eval/$f"
done
grep -q "| constant_velocity |" "$T/eval/table.md"
grep -q '"method": "model"' "$T/eval/eval.json"
# At the sensor's full resolution: truth and baselines at 64 x 2048, the model's answer as it is.
"$BIN/lidarcast-eval" --model "$T/m.lcm" --dataset "$T/sim" --sequences 00 --samples 1 \
  --truth_resolution full --out_dir "$T/evalfull" >/dev/null 2>&1
grep -q "truth and baselines at 64 x 2048, the model (m) at 16 x 128" "$T/evalfull/table.md"
grep -Eq '"truth_width": ?2048' "$T/evalfull/eval.json"
set +e
"$BIN/lidarcast-eval" --model "$T/m.lcm" --dataset "$T/sim" --truth_resolution half 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 && grep -q "truth_resolution must be model or full" "$T/err"
# lidarcast-compare-scans: a drive against itself passes every check; against statistics taken at
# another image height it refuses with a clear error.
"$BIN/lidarcast-compare-scans" --real "$T/sim" --sim "$T/sim" --sensor hdl64e --sensor_height 16 \
  --sensor_width 128 --frames 3 --out_dir "$T/cmp" >/dev/null 2>&1
grep -Eq '"passed": ?true' "$T/cmp/compare.json"
test -s "$T/cmp/side_by_side.png" && test -s "$T/cmp/real_stats.json"
set +e
"$BIN/lidarcast-compare-scans" --real_stats "$T/cmp/real_stats.json" --sim "$T/sim" --frames 3 \
  --out_dir "$T/cmp2" 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 && grep -q "another image height" "$T/err"
# lidarcast-train: one tiny epoch of a refiner, validated on a longer drive than it trains on (its
# progress bar once overflowed there and aborted the process).
"$BIN/lidarcast-sim" --out "$T/sim" --sequences 01 --frames 16 --sensor hdl64e --sensor_height 16 \
  --sensor_width 128 >/dev/null 2>&1
"$BIN/lidarcast-train" --dataset "$T/sim" --train 00 --val 01 --network small --prior ray_tracing \
  --sensor hdl64e --sensor_height 16 --sensor_width 128 --epochs 1 --max_batches 1 \
  --max_val_batches 1 --mirror --out "$T/train" >/dev/null 2>&1
test -s "$T/train/best.lcm" && test -s "$T/train/log.csv"
# lidarcast-train-fusion: a fusion model from two small drives, measured leave-one-drive-out,
# then served through lidarcast-eval over two dataset roots at once (per-drive table, windows.json).
"$BIN/lidarcast-sim" --out "$T/sim2" --sequences 00 --frames 11 --seed 4 --sensor hdl64e \
  --sensor_height 16 --sensor_width 128 >/dev/null 2>&1
"$BIN/lidarcast-train-fusion" --drives "a=$T/sim/sequences/01,b=$T/sim2/sequences/00" \
  --sensor hdl64e --sensor_height 16 --sensor_width 128 --iterations 20 --pixels_per_step 200 \
  --out "$T/fusion.lcm" --out_dir "$T/fusion" >/dev/null 2>&1
test -s "$T/fusion.lcm" && grep -qF "| **mean over drives** |" "$T/fusion/lodo.md"
grep -Eq '"first_frame": ?0' "$T/fusion/lodo.json"
"$BIN/lidarcast-model" info "$T/fusion.lcm" | grep -q "fusion"
"$BIN/lidarcast-eval" --model "$T/fusion.lcm" --dataset "$T/sim:01,$T/sim2:00" --samples 20 \
  --out_dir "$T/evalfusion" >/dev/null 2>&1
grep -q "| sim/01 |" "$T/evalfusion/table.md" && grep -q "| sim2/00 |" "$T/evalfusion/table.md"
grep -Eq '"drive": ?"sim2/00"' "$T/evalfusion/windows.json"
# The same training from a folder of PLY files (the second drive re-projected by lidarcast-project).
bins=$(ls "$T/sim2/sequences/00/velodyne/"*.bin | paste -sd, -)
"$BIN/lidarcast-project" --input "$bins" --sensor hdl64e --sensor_height 16 --sensor_width 128 \
  --ply --png=false --npy=false --out_dir "$T/sim2ply" >/dev/null 2>&1
test "$(ls "$T/sim2ply/"*.ply | wc -l)" -eq 11
"$BIN/lidarcast-train-fusion" --drives "a=$T/sim/sequences/01,b=$T/sim2ply" --lodo=false \
  --sensor hdl64e --sensor_height 16 --sensor_width 128 --iterations 5 --pixels_per_step 200 \
  --out "$T/fusion_ply.lcm" --out_dir "$T/fusion_ply" >/dev/null 2>&1
test -s "$T/fusion_ply.lcm"
# lidarcast-train from recorded drives of any kind: a KITTI sequence and the folder of PLY files.
"$BIN/lidarcast-train" --train_drives "$T/sim2ply" --val_drives "$T/sim/sequences/01" \
  --network small --sensor hdl64e --sensor_height 16 --sensor_width 128 --epochs 1 \
  --max_batches 1 --max_val_batches 1 --out "$T/train_ply" >/dev/null 2>&1
test -s "$T/train_ply/best.lcm" && grep -aq "train $T/sim2ply val" "$T/train_ply/best.lcm"
set +e
"$BIN/lidarcast-train" --train_drives "$T/sim2ply" --network small 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 && grep -q "go together" "$T/err"
# Per driving regime: a table row and a JSON entry per label, each window labelled.
grep -q "| cruising |" "$T/evalfusion/table.md" && grep -q "| standing |" "$T/evalfusion/table.md"
grep -Eq '"regime": ?"turning"' "$T/evalfusion/eval.json"
grep -Eq '"labels": ?\[' "$T/evalfusion/windows.json"
# Scans placed by their own registration: the session odometry, each window alone, the newest pair.
for mode in session window pair; do
  "$BIN/lidarcast-eval" --model "$T/fusion.lcm" --dataset "$T/sim2:00" --samples 2 --icp \
    --odometry $mode --out_dir "$T/eval_$mode" >/dev/null 2>&1
  grep -Eq "\"odometry\": ?\"$mode\"" "$T/eval_$mode/eval.json"
done
set +e
"$BIN/lidarcast-eval" --model "$T/fusion.lcm" --dataset "$T/sim2:00" --odometry gps 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 && grep -q "odometry must be session, window or pair" "$T/err"
# lidarcast-odometry: both methods against the simulated drive's true poses.
"$BIN/lidarcast-odometry" --dataset "$T/sim2:00" --sensor hdl64e --sensor_height 16 \
  --sensor_width 128 --lengths 2,4 --out_dir "$T/odometry" >/dev/null 2>&1
grep -q "| session odometry |" "$T/odometry/odometry.md"
grep -Eq '"method": ?"newest-pair ICP"' "$T/odometry/odometry.json"
set +e
"$BIN/lidarcast-odometry" --dataset "$T/sim2:00" --lengths -3 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 && grep -q "is not a length" "$T/err"
set +e
"$BIN/lidarcast-train-fusion" --drives "a=$T/sim/sequences/01" 2>"$T/err"; rc=$?
set -e
test $rc -eq 1 && grep -q "at least two drives" "$T/err"
# lidarcast-preprocess: the reference's processed layout, one .npy per frame and kind.
"$BIN/lidarcast-preprocess" --dataset "$T/sim" --sensor hdl64e --sensor_height 16 \
  --sensor_width 128 >/dev/null 2>&1
for kind in range xyz intensity; do
  test "$(ls "$T/sim/sequences/00/processed/$kind" | wc -l)" -eq 11
done
# float32 (16, 128) after a 128-byte header; xyz (16, 128, 3)
test "$(stat -c %s "$T/sim/sequences/00/processed/range/000004.npy")" -eq $((128 + 16 * 128 * 4))
test "$(stat -c %s "$T/sim/sequences/00/processed/xyz/000004.npy")" -eq $((128 + 16 * 128 * 12))
grep -q '"frames": 11' "$T/sim/sequences/preprocess_summary.json"
# ... and of one recorded drive, a folder of PLY files.
"$BIN/lidarcast-preprocess" --dataset "$T/sim2ply" --sensor hdl64e --sensor_height 16 \
  --sensor_width 128 --out "$T/pre_ply" >/dev/null 2>&1
test "$(ls "$T/pre_ply/sim2ply/processed/range" | wc -l)" -eq 11
echo "tools CLI ok"
