#!/usr/bin/env bash
# Runs every libFuzzer target (tests/fuzz/*_fuzz.cc) of a tree configured
# with -DSHRINKRL_FUZZ=ON for SECONDS each, from a temporary copy of its
# seed corpus (tests/fuzz/corpus/<target>/; the repository is not
# modified), after replaying its regression inputs
# (tests/fuzz/regressions/<target>/). Prints each target's result and time;
# exits non-zero on any crash, leak, timeout or missing target. Crashing
# inputs are kept in BUILD_DIR/fuzz-artifacts/.
#
#   tests/fuzz/run.sh BUILD_DIR SECONDS
set -uo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD_DIR SECONDS" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "$1" && pwd) || exit 2
seconds=$2
. "$here/../sanitizers/env.sh"
work=$(mktemp -d /tmp/shrinkrl-fuzz.XXXXXX)
trap 'rm -rf "$work"' EXIT
artifacts="$build/fuzz-artifacts"
mkdir -p "$artifacts"

failed=0
for source in "$here"/*_fuzz.cc; do
  name=$(basename "$source" _fuzz.cc)
  bin="$build/tests/fuzz/fuzz_$name"
  t0=$SECONDS
  if [ ! -x "$bin" ]; then
    echo "fuzz: $name: FAILED (no $bin; build with -DSHRINKRL_FUZZ=ON)"
    failed=1
    continue
  fi
  log="$work/$name.log"
  regressions=("$here/regressions/$name"/*)
  if [ -e "${regressions[0]}" ] &&
     ! "$bin" -rss_limit_mb=2048 -timeout=10 "${regressions[@]}" >"$log" 2>&1; then
    tail -n 40 "$log"
    echo "fuzz: $name: FAILED (a regression input crashes again)"
    failed=1
    continue
  fi
  mkdir -p "$work/$name"
  if [ -d "$here/corpus/$name" ]; then cp "$here/corpus/$name"/* "$work/$name/"; fi
  "$bin" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$artifacts/$name-" \
    "$work/$name" >"$log" 2>&1
  rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1)
  if [ $rc -eq 0 ]; then
    echo "fuzz: $name: ok, ${runs:-?} runs, ${cov:-cov: ?}, corpus $(ls "$work/$name" | wc -l), $((SECONDS - t0)) s"
  else
    grep -E '^(==[0-9]+==ERROR|SUMMARY|.*check failed|.*runtime error|.*ALARM)' "$log" | head -n 5
    tail -n 30 "$log"
    echo "fuzz: $name: FAILED (exit $rc; input in $artifacts/), $((SECONDS - t0)) s"
    failed=1
  fi
done
exit $failed
