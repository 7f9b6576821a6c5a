#!/usr/bin/env bash
# The test command: installs dependencies, configures, builds and runs the
# whole suite from a clean checkout. Prints the time of each stage.
#
#   deploy/test.sh [ctest args...]     e.g. deploy/test.sh -L unit
#
# With ctest arguments it builds the whole Release tree and runs only those
# (no deploy or sanitizer stage).
#
# Without, every test runs once, each where it says most:
# - the Release tree (BUILD_DIR, default build) builds the binaries, the
#   end-to-end tests (tests/deploy) and the benchmarks (built, never run),
#   and runs them with `ctest -L integration` (the rpc tests, also
#   labelled so, are not built there), then the `deploy` tests
#   (containers, network namespaces; root) as their own stage;
# - one clang tree with ASan + UBSan (ASAN_DIR, default build-asan) builds
#   the unit and service tests and the fuzz targets, runs `ctest -L unit`
#   and `ctest -R '^rpc/'` there, then every fuzz target for FUZZ_SECONDS
#   (default 30) each, two at a time (tests/fuzz/run.sh).
# The sanitizer tree builds in the background at the lowest CPU and I/O
# priority from the end of the Release build on, so it takes only the time
# the Release tree's tests leave idle; its stage reports the time waited for
# it and its whole build time.
#
# BUILD_DIR, ASAN_DIR and JOBS (default nproc) can be set.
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
if [ $# -gt 0 ]; then
  stage build cmake --build "$BUILD_DIR" -j "$JOBS"
  stage format-check bash -c 'git ls-files "*.cc" "*.h" | xargs clang-format --dry-run --Werror'
  stage test ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" "$@"
  exit 0
fi

stage build cmake --build "$BUILD_DIR" -j "$JOBS" \
  --target shrinkrl_end_to_end_tests shrinkrl_benchmarks
stage format-check bash -c 'git ls-files "*.cc" "*.h" | xargs clang-format --dry-run --Werror'
stage asan-configure env CC=clang CXX=clang++ cmake -S . -B "$ASAN_DIR" \
  -DSHRINKRL_SANITIZE=address -DSHRINKRL_FUZZ=ON -DSHRINKRL_BUILD_BENCH=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -DNDEBUG"
# In its own process group (job control for this one command), so that a
# failing stage stops it whole. Not setsid: a new session gets its own
# scheduler autogroup, which takes an equal share of the CPU whatever nice
# says.
asan_log="$ASAN_DIR/build.log"
asan_t0=$SECONDS
set -m
nice -n 19 ionice -c 3 cmake --build "$ASAN_DIR" -j "$JOBS" \
  --target shrinkrl_unit_rpc_tests shrinkrl_fuzzers </dev/null >"$asan_log" 2>&1 &
asan_pid=$!
set +m
trap 'kill -- -"$asan_pid" 2>/dev/null || kill "$asan_pid" 2>/dev/null || true' EXIT
wait_asan_build() {
  local rc=0
  wait "$asan_pid" || rc=$?
  trap - EXIT
  if [ $rc -ne 0 ]; then
    grep -E 'error|Error' "$asan_log" | head -n 40
    tail -n 40 "$asan_log"
    echo "asan-build: failed (exit $rc); the whole log is $asan_log"
    return $rc
  fi
  tail -n 1 "$asan_log"
  echo "asan-build: built in $((SECONDS - asan_t0)) s in all, in the background since the Release build"
}
stage test ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" -L integration
stage deploy ctest --test-dir "$BUILD_DIR" --output-on-failure -L deploy
stage asan-build wait_asan_build
asan_ctest() (
  . tests/sanitizers/env.sh
  ctest --test-dir "$ASAN_DIR" --output-on-failure -j "$JOBS" -L unit
  ctest --test-dir "$ASAN_DIR" --output-on-failure -j "$JOBS" -R '^rpc/'
)
stage asan-test asan_ctest
stage fuzz tests/fuzz/run.sh "$ASAN_DIR" "$FUZZ_SECONDS"
