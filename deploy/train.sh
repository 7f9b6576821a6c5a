#!/usr/bin/env bash
# The training command: installs dependencies, configures, builds, and runs
# a default training job (Hopper, PPO-MBS, 100 000 steps, seed 0) as a model
# server, a learner and two actors on loopback, writing
# runs/hopper-ppo-mbs-s0/ (with logs/ of each process) and its plots; on the
# way it installs the Python module where /usr/bin/python3 finds it (when
# the build makes one; as root). Extra arguments go to `shrinkrl train`
# (e.g. --steps 1000000 --name long).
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
# The Python module (docs/python.md), where Debian's python3 finds it.
if grep -q '^SHRINKRL_BUILD_PYTHON:INTERNAL=ON$' "$BUILD_DIR/CMakeCache.txt"; then
  cmake --build "$BUILD_DIR" -j "$JOBS" --target shrinkrl_python
  cmake --install "$BUILD_DIR" --component python ||
    echo "train.sh: the Python module is not installed (not root?); use PYTHONPATH=$BUILD_DIR/python" >&2
fi
# The value of flag $1 among the arguments after it ("--flag v" or
# "--flag=v"), or $2 when they do not give it.
value_of() {
  local flag=$1 value=$2 a
  shift 2
  while [ $# -gt 0 ]; do
    a=$1
    shift
    if [ "$a" = "$flag" ] && [ $# -gt 0 ]; then value=$1; fi
    case "$a" in "$flag="*) value=${a#*=} ;; esac
  done
  printf '%s' "$value"
}
gives() { [ "$(value_of "$1" "" "${@:2}")" != "" ]; }
# The defaults the arguments do not override (--task replaces --env).
args=()
for default in "--env hopper" "--algo ppo-mbs" "--actors 2" "--steps 100000" "--seed 0"; do
  flag=${default%% *}
  if gives "$flag" "$@" || { [ "$flag" = --env ] && gives --task "$@"; }; then
    continue
  fi
  args+=("$flag" "${default#* }")
done
"$BUILD_DIR/deploy/shrinkrl" train "${args[@]}" "$@"
# The run directory, as shrinkrl train names it (<env>-<algo>-s<seed>).
name=$(value_of --name "" "$@")
if [ -z "$name" ] && ! gives --task "$@"; then
  name=$(value_of --env hopper "$@")-$(value_of --algo ppo-mbs "$@")-s$(value_of --seed 0 "$@")
fi
run_dir=$(value_of --out runs "$@")/$name
if [ -n "$name" ] && [ -d "$run_dir" ]; then
  "$BUILD_DIR/deploy/shrinkrl" plot "$run_dir" || true
  echo "run directory: $run_dir"
fi
