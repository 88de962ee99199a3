#!/usr/bin/env bash
# The figures of docs/TRAINING.md "Your own sensor": for a simulated VLP-16 and OS1-128, fit the
# sensor from drives 00-02, train a fusion model on them leave-one-drive-out with the flags given
# (default: the documented recipe), and evaluate it on the held-out drive 03 and on six more
# held-out drives (10-15, 24 scans each). Writes OUT/figures.md and OUT/figures.json.
#   bash scripts/own_sensor_figures.sh OUT [lidarcast-train-fusion flags...]
set -euo pipefail
if [ $# -lt 1 ] || [ "$1" = "--help" ] || [ "$1" = "-h" ]; then
  sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
repo=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$repo/build}
out=$(mkdir -p "$1" && cd "$1" && pwd)
shift
flags=("$@")
if [ ${#flags[@]} -eq 0 ]; then
  flags=(--constant_velocity_steps 5 --constant_velocity_below 0.3 --newest_within 2.5
    --empty_cost 2)
fi
for tool in lidarcast-sim lidarcast-fit-sensor lidarcast-train-fusion lidarcast-eval; do
  [ -x "$build/tools/$tool" ] || { echo "missing $build/tools/$tool (bash scripts/build.sh)" >&2; exit 1; }
done

for sensor in vlp16 os1-128; do
  dir=$out/$sensor
  echo "== $sensor: simulating, fitting, training, evaluating" >&2
  "$build/tools/lidarcast-sim" --out "$dir/sim" --sequences 00-03 --frames 14 --seed 12 \
    --sensor "$sensor" >"$dir.sim.log" 2>&1
  "$build/tools/lidarcast-sim" --out "$dir/held" --sequences 10-15 --frames 24 --seed 12 \
    --sensor "$sensor" >>"$dir.sim.log" 2>&1
  "$build/tools/lidarcast-fit-sensor" --dataset "$dir/sim:00-02" --frames 12 --name "$sensor" \
    --out "$dir/sensor.json" --out_dir "$dir/fit" >"$dir.fit.log" 2>&1
  s=$dir/sim/sequences
  "$build/tools/lidarcast-train-fusion" --sensor "$dir/sensor.json" \
    --drives "a=$s/00,b=$s/01,c=$s/02" "${flags[@]}" --out "$dir/model.lcm" \
    --out_dir "$dir/train"
  "$build/tools/lidarcast-eval" --model "$dir/model.lcm" --dataset "$dir/sim:03" --samples 20 \
    --out_dir "$dir/eval-03"
  "$build/tools/lidarcast-eval" --model "$dir/model.lcm" --dataset "$dir/held:10-15" \
    --samples 200 --out_dir "$dir/eval-10-15"
done

python3 - "$out" "${flags[*]}" <<'PY'
import json, sys

out, flags = sys.argv[1], sys.argv[2]
figures = {"flags": flags, "sensors": {}}
for sensor in ("vlp16", "os1-128"):
    d = f"{out}/{sensor}"
    lodo = json.load(open(f"{d}/train/lodo.json"))
    entry = {"lodo": {k: {m["method"]: m["mean_over_drives"] for m in lodo[k]["methods"]}
                      for k in ("with_poses", "icp")},
             "fallback_to_constant_velocity": lodo["fallback_to_constant_velocity"]}
    for split in ("03", "10-15"):
        e = json.load(open(f"{d}/eval-{split}/eval.json"))
        entry[split] = {m["method"]: m["mean"] for m in e["methods"]}
    figures["sensors"][sensor] = entry
json.dump(figures, open(f"{out}/figures.json", "w"), indent=2)


def versus(m):
    better = min(m["constant_velocity"], m["ray_tracing"])
    return "%.3f (%+.1f%%)" % (m["model"], 100 * (m["model"] / better - 1))


lines = [f"Flags: {flags}", "",
         "Chamfer distance [m^2]. Leave-one-drive-out on 00-02, mean over drives: fusion against "
         "constant velocity. Held out: the model against the better baseline.", "",
         "| sensor | LODO with poses | LODO by ICP | 03: model | constant velocity | ray tracing "
         "| 10-15: model | constant velocity | ray tracing |",
         "|---|---|---|---|---|---|---|---|---|"]
for sensor, e in figures["sensors"].items():
    lodo = [f'{e["lodo"][k]["fusion"]:.3f} vs {e["lodo"][k]["constant_velocity"]:.3f}'
            for k in ("with_poses", "icp")]
    if e["fallback_to_constant_velocity"]:
        lodo[0] += " (fallback)"
    held = []
    for split in ("03", "10-15"):
        m = e[split]
        held += [versus(m), f'{m["constant_velocity"]:.3f}', f'{m["ray_tracing"]:.3f}']
    lines.append("| " + " | ".join([sensor] + lodo + held) + " |")
open(f"{out}/figures.md", "w").write("\n".join(lines) + "\n")
PY
cat "$out/figures.md"
