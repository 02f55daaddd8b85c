#!/usr/bin/env bash
# Seed sweep of a scenario with link latency (not a CI step): writes a copy of the scenario with
# params.sim.pose_latency_s / command_latency_s / latency_prediction set, runs
# `agv-station simulate --seed N --noise NOISE` for N = 1..SEEDS (the seed only matters with
# lidar noise), and prints one line per run and a final JSON line counting the runs that ended
# with zero collisions, the goal reached and a final formation error <= 0.05 m.
# usage: tests/load/latency_sweep.sh [SEEDS=50] [POSE_LATENCY_S=0.1] [COMMAND_LATENCY_S=0.1]
#        [NOISE_M=0.01] [PREDICTION=true] [SCENARIO=sim/scenarios/paper.json]
#   (from the checkout, after a build of agv-station)
set -euo pipefail
cd "$(dirname "$0")/../.."
seeds=${1:-50}
pose_latency=${2:-0.1}
command_latency=${3:-0.1}
noise=${4:-0.01}
prediction=${5:-true}
scenario=${6:-sim/scenarios/paper.json}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
python3 - "$scenario" "$dir/scenario.json" "$pose_latency" "$command_latency" "$prediction" <<'PY'
import json, sys
src, dst, pose, cmd, pred = sys.argv[1:]
d = json.load(open(src))
sim = d.setdefault("params", {}).setdefault("sim", {})
sim["pose_latency_s"] = float(pose)
sim["command_latency_s"] = float(cmd)
sim["latency_prediction"] = pred == "true"
json.dump(d, open(dst, "w"))
PY
for seed in $(seq "$seeds"); do
  build/agv-station simulate --scenario "$dir/scenario.json" --seed "$seed" --noise "$noise" |
    tail -1 >"$dir/run-$seed.json"
done
python3 - "$dir" "$seeds" "$pose_latency" "$command_latency" "$noise" "$prediction" <<'PY'
import json, sys
d, n, pose, cmd, noise, pred = sys.argv[1], int(sys.argv[2]), *sys.argv[3:]
good, mode_changes, reversals, peak_alpha = 0, 0, 0, 0.0
for seed in range(1, n + 1):
    j = json.load(open(f"{d}/run-{seed}.json"))
    ok = j["collisions"] == 0 and j["goal_reached"] and j["final_formation_error_m"] <= 0.05
    good += ok
    t = j["motion"]["total"]
    mode_changes += t["mode_changes"]
    reversals += t["turn_rate_reversals"]
    peak_alpha = max(peak_alpha, t["peak_angular_accel_radps2"])
    print(f"seed {seed}: collisions {j['collisions']} goal {j['goal_reached']} "
          f"final_formation_error_m {j['final_formation_error_m']:.4f} "
          f"out_of_formation {[m['vehicle'] for m in j['out_of_formation']]} "
          f"mode_changes {t['mode_changes']} reversals {t['turn_rate_reversals']}")
print(json.dumps({"runs": n, "good": good, "pose_latency_s": float(pose),
                  "command_latency_s": float(cmd), "noise_m": float(noise),
                  "prediction": pred == "true", "mean_mode_changes": mode_changes / n,
                  "mean_turn_rate_reversals": reversals / n,
                  "peak_angular_accel_radps2": peak_alpha}))
PY
