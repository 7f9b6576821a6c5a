#!/usr/bin/env bash
# The test command: installs dependencies, configures, builds and runs the
# whole suite from a clean checkout. Prints the time of each stage. The
# `deploy` tests (containers, network namespaces; root) run as their own
# stage after the others.
#
#   deploy/test.sh [ctest args...]     e.g. deploy/test.sh -L unit
#
# With ctest arguments only the `test` stage runs them (no deploy stage).
# Without, the sanitizer stages follow: one clang tree with ASan + UBSan
# (ASAN_DIR, default build-asan) builds the unit and service tests and the
# fuzz targets, runs `ctest -L unit` and `ctest -R '^rpc/'` there and then
# every fuzz target for FUZZ_SECONDS (default 30) each (tests/fuzz/run.sh).
#
# BUILD_DIR (default build) and JOBS (default nproc) can be set.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
ASAN_DIR=${ASAN_DIR:-build-asan}
FUZZ_SECONDS=${FUZZ_SECONDS:-30}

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
  stage asan-configure env CC=clang CXX=clang++ cmake -S . -B "$ASAN_DIR" \
    -DSHRINKRL_SANITIZE=address -DSHRINKRL_FUZZ=ON -DSHRINKRL_BUILD_BENCH=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
  stage asan-build cmake --build "$ASAN_DIR" -j "$JOBS" \
    --target shrinkrl_unit_rpc_tests shrinkrl_fuzzers
  asan_ctest() (
    . tests/sanitizers/env.sh
    ctest --test-dir "$ASAN_DIR" --output-on-failure -j "$JOBS" -L unit
    ctest --test-dir "$ASAN_DIR" --output-on-failure -j "$JOBS" -R '^rpc/'
  )
  stage asan-test asan_ctest
  stage fuzz tests/fuzz/run.sh "$ASAN_DIR" "$FUZZ_SECONDS"
fi
