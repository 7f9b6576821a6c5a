#!/usr/bin/env bash
# Runs every libFuzzer target (tests/fuzz/*_fuzz.cc) of a tree configured
# with -DSHRINKRL_FUZZ=ON for SECONDS each, from a temporary copy of its
# seed corpus (tests/fuzz/corpus/<target>/; the repository is not
# modified), after replaying its regression inputs
# (tests/fuzz/regressions/<target>/). JOBS targets (default nproc) run at
# once, each on one core. Prints each target's result and time, in the
# targets' order; exits non-zero on any crash, leak, timeout or missing
# target. Crashing inputs are kept in BUILD_DIR/fuzz-artifacts/.
#
#   [JOBS=N] tests/fuzz/run.sh BUILD_DIR SECONDS
set -uo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD_DIR SECONDS" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "$1" && pwd) || exit 2
seconds=$2
jobs=${JOBS:-$(nproc)}
. "$here/../sanitizers/env.sh"
work=$(mktemp -d /tmp/shrinkrl-fuzz.XXXXXX)
trap 'rm -rf "$work"' EXIT
artifacts="$build/fuzz-artifacts"
mkdir -p "$artifacts"

# Fuzzes one target; its report goes to $work/<name>.result, and its exit
# status says whether it passed.
fuzz_one() {
  local name=$1 t0=$SECONDS
  local bin="$build/tests/fuzz/fuzz_$name" log="$work/$name.log"
  exec >"$work/$name.result" 2>&1
  if [ ! -x "$bin" ]; then
    echo "fuzz: $name: FAILED (no $bin; build with -DSHRINKRL_FUZZ=ON)"
    return 1
  fi
  local regressions=("$here/regressions/$name"/*)
  if [ -e "${regressions[0]}" ] &&
     ! "$bin" -rss_limit_mb=2048 -timeout=10 "${regressions[@]}" >"$log" 2>&1; then
    tail -n 40 "$log"
    echo "fuzz: $name: FAILED (a regression input crashes again)"
    return 1
  fi
  mkdir -p "$work/$name"
  if [ -d "$here/corpus/$name" ]; then cp "$here/corpus/$name"/* "$work/$name/"; fi
  "$bin" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$artifacts/$name-" \
    "$work/$name" >"$log" 2>&1
  local rc=$?
  local runs cov
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1)
  if [ $rc -eq 0 ]; then
    echo "fuzz: $name: ok, ${runs:-?} runs, ${cov:-cov: ?}, corpus $(ls "$work/$name" | wc -l), $((SECONDS - t0)) s"
    return 0
  fi
  grep -E '^(==[0-9]+==ERROR|SUMMARY|.*check failed|.*runtime error|.*ALARM)' "$log" | head -n 5
  tail -n 30 "$log"
  echo "fuzz: $name: FAILED (exit $rc; input in $artifacts/), $((SECONDS - t0)) s"
  return 1
}

names=()
for source in "$here"/*_fuzz.cc; do names+=("$(basename "$source" _fuzz.cc)"); done
failed=0
pids=()
for i in "${!names[@]}"; do
  # Keep at most $jobs running: wait for the oldest still running.
  if [ ${#pids[@]} -ge "$jobs" ]; then
    wait "${pids[0]}" || failed=1
    pids=("${pids[@]:1}")
  fi
  fuzz_one "${names[$i]}" &
  pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
for name in "${names[@]}"; do cat "$work/$name.result"; done
exit $failed
