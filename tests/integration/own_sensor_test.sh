#!/usr/bin/env bash
# Bring your own sensor, end to end, on simulated VLP-16 and OS1-128 drives: fit the sensor from
# its recordings (lidarcast-fit-sensor), train a fusion model on them leave-one-drive-out
# (lidarcast-train-fusion --sensor FITTED.json), evaluate it on a held-out drive, serve it from a
# model repository beside the shipped HDL-64E default, and stream a drive of that sensor with the
# client choosing the model by sensor: answered by its own model without a sensor warning, while
# the default model flags the same scans. Usage: own_sensor_test.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/replicas_lib.sh"
json() { $PY -c "import json, sys; d = json.load(open(sys.argv[1])); print(*[$1])" "$2"; }

mkdir -p "$work/repo/hdl64e/1"
cp "$root/models/fusion-hdl64e-64x2048.lcm" "$work/repo/hdl64e/1/model.lcm"
for sensor in vlp16 os1-128; do
  "$build/tools/lidarcast-sim" --out "$work/$sensor" --sequences 00-03 --frames 14 --seed 12 \
    --sensor "$sensor" >"$work/sim-$sensor.log" 2>&1 || fail "simulating $sensor"
  "$build/tools/lidarcast-fit-sensor" --dataset "$work/$sensor:00-02" --frames 12 \
    --name "$sensor-fitted" --out "$work/$sensor.json" --out_dir "$work/fit-$sensor" \
    >"$work/fit-$sensor.log" 2>&1 || fail "fitting $sensor"
  fitted=$(json "d['height'], d['width'], d['name']" "$work/$sensor.json")
  case $sensor in
    vlp16) [ "$fitted" = "16 1800 vlp16-fitted" ] || fail "vlp16 fitted as $fitted" ;;
    os1-128) [ "$fitted" = "128 1024 os1-128-fitted" ] || fail "os1-128 fitted as $fitted" ;;
  esac
  mkdir -p "$work/repo/$sensor/1"
  "$build/tools/lidarcast-train-fusion" --sensor "$work/$sensor.json" \
    --drives "a=$work/$sensor/sequences/00,b=$work/$sensor/sequences/01,c=$work/$sensor/sequences/02" \
    --constant_velocity_steps 5 --constant_velocity_below 0.3 --newest_within 2.5 --empty_cost 2 \
    --iterations 40 --pixels_per_step 1000 --out "$work/repo/$sensor/1/model.lcm" \
    --out_dir "$work/train-$sensor" >"$work/train-$sensor.log" 2>&1 || fail "training $sensor"
  grep -qF "| **mean over drives** |" "$work/train-$sensor/lodo.md" || fail "no $sensor LODO table"
  "$build/tools/lidarcast-eval" --model "$work/repo/$sensor/1/model.lcm" --dataset "$work/$sensor:03" \
    --samples 4 --out_dir "$work/eval-$sensor" >"$work/eval-$sensor.log" 2>&1 || fail "eval $sensor"
  grep -q "| model |" "$work/eval-$sensor/table.md" || fail "no $sensor eval table"
  # A selector behind constant velocity leave-one-drive-out is not served: the model is constant
  # velocity on the held-out drive, to the last digit.
  if [ "$(json "d['fallback_to_constant_velocity']" "$work/train-$sensor/lodo.json")" = True ]; then
    means=$(json "*[m['mean'] for m in d['methods'] if m['method'] in ('model', 'constant_velocity')]" \
      "$work/eval-$sensor/eval.json")
    read -r model cv <<<"$means"
    [ "$model" = "$cv" ] || fail "$sensor: the fallback model is not constant velocity ($means)"
  fi
done

port=$(free_port); metrics=$(free_port)
"$build/server/lidarcast-server" --model_repository "$work/repo" --model_name hdl64e \
  --repository_poll_s 0 --address "127.0.0.1:$port" --metrics_address 127.0.0.1 \
  --metrics_port "$metrics" >"$work/server.log" 2>&1 &
pids+=($!)
wait_health "127.0.0.1:$port" || fail "the server did not start"
for sensor in vlp16 os1-128; do
  drive="$work/$sensor/sequences/03"
  "$build/client/lidarcast-client" --target "127.0.0.1:$port" --sequence "$drive" --rate 10 \
    --encoding range --model_for_sensor "$sensor-fitted" --json_out "$work/own-$sensor.json" \
    >"$work/client-own-$sensor.log" 2>&1 || fail "client on $sensor's own model"
  got=$(json "d['predictions'], d['predictor'], len(d['sensor_mismatch']), len(d['errors'])" \
    "$work/own-$sensor.json")
  [ "$got" = "10 $sensor/1 0 0" ] || fail "$sensor on its own model: $got"
  "$build/client/lidarcast-client" --target "127.0.0.1:$port" --sequence "$drive" --rate 10 \
    --encoding range --sensor_id "$sensor-on-default" --json_out "$work/default-$sensor.json" \
    >"$work/client-default-$sensor.log" 2>&1 || fail "client on the default model"
  flagged=$(json "d['predictor'], d['sensor_mismatch'].get('vertical_fov', 0)" \
    "$work/default-$sensor.json")
  [ "$flagged" = "hdl64e/1 10" ] || fail "$sensor on the HDL-64E default: $flagged"
  echo "$sensor: fitted $(json "d['height'], d['width']" "$work/$sensor.json"); $(grep -F \
    "| **mean over drives** |" "$work/train-$sensor/lodo.md")"
done
echo "own sensor ok"
