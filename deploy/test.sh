#!/usr/bin/env bash
# The test command: installs dependencies, configures, builds and runs the
# whole suite from a clean checkout. Prints the time of each stage. The
# `deploy` tests (containers, network namespaces; root) run as their own
# stage after the others.
#
#   deploy/test.sh [ctest args...]     e.g. deploy/test.sh -L unit
#
# With ctest arguments only the `test` stage runs them (no deploy stage).
#
# BUILD_DIR (default build) and JOBS (default nproc) can be set.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}

stage() {
  local name=$1; shift
  local t0=$SECONDS
  echo "=== stage: $name"
  "$@"
  echo "=== stage: $name took $((SECONDS - t0)) s"
}

stage install-deps deploy/install-deps.sh build test deploy
stage configure cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
stage build cmake --build "$BUILD_DIR" -j "$JOBS"
stage format-check bash -c 'git ls-files "*.cc" "*.h" | xargs clang-format --dry-run --Werror'
if [ $# -gt 0 ]; then
  stage test ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" "$@"
else
  stage test ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" -LE deploy
  stage deploy ctest --test-dir "$BUILD_DIR" --output-on-failure -L deploy
fi
