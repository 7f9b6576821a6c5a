#!/usr/bin/env bash
# Actor scaling (docs/deploy.md): steps/s of the whole system — model-free
# PPO on Hopper, `shrinkrl train` with 1, 2, 4, ... actor processes on
# loopback — next to one actor's stand-alone rate (the tasks benchmark,
# measured in the same script). Each point is a fresh 100 000-step run with
# seed 0 and no evaluation; the rate is env_steps / wall_s of its last
# iteration, so learner updates are included.
#
#   tests/bench/scaling.sh [BUILD_DIR] [OUT_DIR] [ACTOR_COUNTS...]
#   (default counts: 1 2 4; on a many-core machine e.g. $(seq 1 14))
set -euo pipefail
build=${1:-build}
out=${2:-runs/scaling}
shift 2 || true
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(1 2 4)
mkdir -p "$out"
"$build/tests/bench_env_step_bench" --benchmark_filter='/hopper$' \
  --benchmark_repetitions=3 > "$out/actor-standalone.txt" 2>&1
standalone=$(awk -F'|' '/^\| hopper/ {gsub(/ /, "", $8); print $8}' \
  "$out/actor-standalone.txt")
echo "cores $(nproc); one actor stand-alone: $standalone steps/s"
echo "| actors | batch steps/s | system steps/s | vs one stand-alone actor |"
echo "|---|---|---|---|"
for n in "${counts[@]}"; do
  rm -rf "${out:?}/actors-$n"
  "$build/deploy/shrinkrl" train --env hopper --algo ppo --steps 100000 \
    --seed 0 --eval-steps 0 --actors "$n" --out "$out" --name "actors-$n" \
    > "$out/actors-$n.log" 2>&1
  /usr/bin/python3 - "$out/actors-$n/metrics.csv" "$n" "$standalone" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
last = rows[-1]
system = float(last["env_steps"]) / float(last["wall_s"])
collect = sum(float(r["collect_s"]) for r in rows)
batch = float(last["env_steps"]) / collect
print(f"| {sys.argv[2]} | {batch:.0f} | {system:.0f} | {system / float(sys.argv[3]):.2f} |")
PY
done
