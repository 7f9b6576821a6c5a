#!/usr/bin/env bash
# Issue 5's measurement (docs/training.md "distributed"): Hopper, 1M
# environment steps, seed 0, each algorithm as a model server, a learner and
# 2 actors on loopback (`shrinkrl train --actors 2`), next to the actors'
# stand-alone rate from the tasks benchmark measured in the same script.
# Resumable: a finished run (its DONE marker) is skipped, an unfinished one
# continues with --resume.
#
#   tests/bench/hopper_1m_distributed.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
build=${1:-build}
out=${2:-runs/hopper-1m-distributed}
bin="$build/deploy/shrinkrl"
[ -x "$bin" ] || { echo "missing $bin: build first" >&2; exit 1; }
mkdir -p "$out"
"$build/tests/bench_env_step_bench" --benchmark_filter='/hopper$' \
  --benchmark_repetitions=3 > "$out/actor-standalone.txt" 2>&1
grep '^| hopper' "$out/actor-standalone.txt" || true
run() {
  local name=$1; shift
  if [ -f "$out/$name/DONE" ]; then echo "$name: done already"; return; fi
  local resume=()
  [ -f "$out/$name/config.json" ] && resume=(--resume)
  local t0=$SECONDS
  "$bin" train --env hopper --steps 1000000 --seed 0 --actors 2 \
    --out "$out" --name "$name" "${resume[@]}" "$@" > "$out/$name.log" 2>&1
  echo "$((SECONDS - t0))" > "$out/$name/DONE"
  echo "$name: $((SECONDS - t0)) s"
}
run ppo --algo ppo
run ppo-sts --algo ppo-sts
run ppo-mbs --algo ppo-mbs
