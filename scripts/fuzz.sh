#!/usr/bin/env bash
# Runs every libFuzzer target (tests/fuzz) for SECONDS each (default 60; CI's figure), from the
# seed corpora in tests/fuzz/corpus, in scripts/sanitize.sh's address build (ASAN + UBSAN).
#   scripts/fuzz.sh [SECONDS] [TARGET...]
# LIDARCAST_FUZZ_SEED (default 1, as CI runs it: the same mutations on every run; 0 for a new
# random seed each run) seeds libFuzzer.
# New inputs go to build-address/fuzz/corpus/TARGET, crashes to build-address/fuzz/findings/,
# and a summary (executions, coverage, findings per target) to build-address/fuzz/report.json.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(scan_decode_fuzzer prediction_decode_fuzzer npy_fuzzer
                                     kitti_fuzzer point_cloud_file_fuzzer model_metadata_fuzzer
                                     model_file_fuzzer)
bash scripts/sanitize.sh address --build-only "${targets[@]}"
out=build-address/fuzz
mkdir -p "$out/findings"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0"
status=0
report="["
for target in "${targets[@]}"; do
  mkdir -p "$out/corpus/$target"
  log=$out/$target.log
  echo "fuzz: $target for ${seconds}s"
  rc=0
  asan_options=$ASAN_OPTIONS
  # Full allocation stacks through LibTorch (built without frame pointers), so that the
  # suppression of its known leak (tests/sanitizers/lsan.supp) can match.
  [ "$target" = model_file_fuzzer ] && asan_options+=":fast_unwind_on_malloc=0"
  ASAN_OPTIONS=$asan_options "build-address/tests/fuzz/$target" "$out/corpus/$target" "tests/fuzz/corpus/$target" \
    -max_total_time="$seconds" -seed="${LIDARCAST_FUZZ_SEED:-1}" -timeout=20 -rss_limit_mb=4096 -max_len=400000 \
    -artifact_prefix="$out/findings/$target-" -print_final_stats=1 >"$log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  findings=$(find "$out/findings" -name "$target-*" | wc -l)
  echo "fuzz: $target rc=$rc executions=${runs:-0} coverage=${cov:-0} findings=$findings"
  # libFuzzer's out-of-memory exit (71) on model files is a known, open finding: LibTorch's
  # unpickler allocates what a file declares (docs/RELIABILITY.md). Model files come from the
  # operator, not from clients; the OOM is reported, every crash still fails the run.
  if [ "$rc" -eq 71 ] && [ "$target" = model_file_fuzzer ]; then
    echo "fuzz: $target: out of memory on a model file declaring huge tensors (known, reported)"
  elif [ "$rc" -ne 0 ]; then
    status=1
    grep -m1 -A30 "ERROR\|==ERROR\|runtime error\|deadly signal" "$log" || tail -30 "$log"
  fi
  report+="{\"target\":\"$target\",\"seconds\":$seconds,\"executions\":${runs:-0},"
  report+="\"coverage\":${cov:-0},\"findings\":$findings,\"exit\":$rc},"
done
echo "${report%,}]" >"$out/report.json"
echo "fuzz: report in $out/report.json"
exit $status
