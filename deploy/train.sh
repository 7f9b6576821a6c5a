#!/usr/bin/env bash
# The training command: installs dependencies, configures, builds, and runs
# a default training job (Hopper, PPO-MBS, 100 000 steps, seed 0) as a model
# server, a learner and two actors on loopback, writing
# runs/hopper-ppo-mbs-s0/ (with logs/ of each process) and its plots. Extra arguments go
# to `shrinkrl train` (e.g. --steps 1000000 --name long).
#
#   deploy/train.sh [shrinkrl train flags...]
#
# BUILD_DIR (default build) and JOBS (default nproc) can be set.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
deploy/install-deps.sh build
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$JOBS" --target shrinkrl shrinkrl-learner \
  shrinkrl-actor shrinkrl-model-server
args=(--env hopper --algo ppo-mbs --actors 2 --steps 100000 --seed 0)
name=hopper-ppo-mbs-s0
for a in "$@"; do [ "$a" = "--name" ] && name=""; done
[ -z "$name" ] || args+=(--name "$name")
"$BUILD_DIR/deploy/shrinkrl" train "${args[@]}" "$@"
if [ -n "$name" ]; then
  "$BUILD_DIR/deploy/shrinkrl" plot "runs/$name" || true
  echo "run directory: runs/$name"
fi
