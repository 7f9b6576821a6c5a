#!/usr/bin/env bash
# PyTorch PPO (tests/bench/cleanrl_ppo.py, CleanRL's ppo_continuous_action
# as written from its published facts, stepping shrinkrl's task through the
# Python module) against `shrinkrl train --preset cleanrl --in-process`, on
# one core, same task and seed, one after the other in one run; prints the
# wall time to STEPS and the final return of each (docs/PERFORMANCE.md).
# Resumable: run it again with the same OUT and each side continues.
#
#   tests/bench/cleanrl_compare.sh BUILD_DIR OUT [TASK] [SEED] [STEPS] [CORE]
set -euo pipefail
build=$1 out=$2 task=${3:-hopper} seed=${4:-0} steps=${5:-1000000} core=${6:-0}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
taskset -c "$core" "$build/deploy/shrinkrl" train --preset cleanrl --in-process \
  --env "$task" --seed "$seed" --steps "$steps" --out "$out" --name shrinkrl \
  --resume-if-exists
PYTHONPATH="$build/python" taskset -c "$core" /usr/bin/python3 "$here/cleanrl_ppo.py" \
  --task "$task" --seed "$seed" --steps "$steps" --out "$out/torch"
/usr/bin/python3 - "$out" <<'PY'
import csv, json, os, sys
out = sys.argv[1]
def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
m = rows(os.path.join(out, "shrinkrl", "metrics.csv"))
# The mean training-episode return of the last 10 % of the steps: the same
# statistic for both sides (CleanRL reports training episodes).
def tail_mean(pairs):
    last = pairs[-1][0]
    vals = [r for s, r in pairs if s >= 0.9 * last and r == r]
    return sum(vals) / len(vals) if vals else float("nan")
def num(x):
    try:
        return float(x)
    except ValueError:
        return float("nan")
ours = [(num(r["env_steps"]), num(r["train_return"])) for r in m]
torch_rows = rows(os.path.join(out, "torch", "progress.csv"))
theirs = [(num(r["env_steps"]), num(r["episode_return_mean"])) for r in torch_rows]
wall_ours = num(m[-1]["wall_s"])
wall_theirs = num(torch_rows[-1]["wall_s"])
print("| implementation | env steps | wall s | training return, last 10 % of steps |")
print("|---|---|---|---|")
print(f"| shrinkrl train --preset cleanrl --in-process | {ours[-1][0]:.0f} | {wall_ours:.0f} | {tail_mean(ours):.1f} |")
print(f"| PyTorch PPO through shrinkrl.make | {theirs[-1][0]:.0f} | {wall_theirs:.0f} | {tail_mean(theirs):.1f} |")
print(f"\nwall ratio PyTorch / shrinkrl: {wall_theirs / wall_ours:.2f}")
PY
