#!/usr/bin/env bash
# The Hopper comparison of docs/training.md: 1M environment steps, seed 0,
# in-process, each algorithm with the paper preset and PPO with the cleanrl
# preset. Long (tens of minutes on 2 cores); resumable at the granularity of
# runs: a finished run (its DONE marker) is skipped, an unfinished one is
# started again from scratch.
#
#   tests/bench/hopper_1m.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
build=${1:-build}
out=${2:-runs/hopper-1m}
bin="$build/deploy/shrinkrl"
[ -x "$bin" ] || { echo "missing $bin: build first" >&2; exit 1; }
mkdir -p "$out"
run() {
  local name=$1; shift
  if [ -f "$out/$name/DONE" ]; then echo "$name: done already"; return; fi
  rm -rf "${out:?}/$name"
  local t0=$SECONDS
  "$bin" train --in-process --env hopper --steps 1000000 --seed 0 \
    --out "$out" --name "$name" "$@" > "$out/$name.log" 2>&1
  echo "$((SECONDS - t0))" > "$out/$name/DONE"
  echo "$name: $((SECONDS - t0)) s"
}
run ppo-paper --algo ppo
run ppo-cleanrl --algo ppo --preset cleanrl
run ppo-sts-paper --algo ppo-sts
run ppo-mbs-paper --algo ppo-mbs
