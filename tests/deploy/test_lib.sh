# shellcheck shell=bash
# Sourced first by the deploy tests that start containers or namespaces
# (compose, netns, swarm, swarm_nodes): their log lines, their skip rule
# and their bounded waits.
#
#   . tests/deploy/test_lib.sh NAME
#   say TEXT...          "NAME [S s]: TEXT", S the seconds since the source
#   skip REASON          exit 77 (CTest: skipped); with CI=true exit 1
#   fail REASON          say FAIL, the script's dump() if it has one, exit 1
#   wait_for SECONDS DESCRIPTION COMMAND...
#                        until COMMAND succeeds (its output dropped), or
#                        fail; calls the script's wait_guard() each round
#                        if it has one (to fail early on a dead daemon)
test_name=$1
t0=$SECONDS
say() { echo "$test_name [$((SECONDS - t0)) s]: $*"; }
skip() {
  if [ "${CI:-}" = true ]; then say "FAIL (CI=true, so no skip): $*"; exit 1; fi
  say "SKIP: $*"; exit 77
}
fail() {
  say "FAIL: $*"
  if declare -F dump > /dev/null; then dump; fi
  exit 1
}
wait_for() {
  local secs=$1 what=$2; shift 2
  local until=$((SECONDS + secs))
  while [ $SECONDS -lt $until ]; do
    if "$@" >/dev/null 2>&1; then return 0; fi
    if declare -F wait_guard > /dev/null; then wait_guard; fi
    sleep 0.5
  done
  fail "no $what within $secs s"
}
