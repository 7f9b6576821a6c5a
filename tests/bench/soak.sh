#!/usr/bin/env bash
# The soak of issue 10 (docs/RELIABILITY.md; not in CI): real distributed
# PPO-MBS training (`shrinkrl train`: a model server, a learner and 2 actors
# on loopback) for MINUTES minutes, with an actor, the model server or the
# learner killed (SIGKILL) at seeded random times. The launcher restarts
# actors and the model server itself; a killed learner ends the launcher,
# and the soak starts it again with --resume-if-exists, as compose's
# `restart: on-failure` would. At the end it stops the run (SIGINT),
# evaluates the final checkpoint and writes OUT/report.md: the faults
# injected, the iterations completed, the fallbacks, the chunk counters of
# every learner process that ended cleanly, and the evaluation.
#
#   tests/bench/soak.sh [BUILD_DIR] [OUT_DIR] [MINUTES] [SEED]
#
# Resumable: run it again on the same OUT_DIR and the run goes on from its
# newest checkpoint (the report then covers this invocation's faults).
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
out=${2:-runs/soak}
minutes=${3:-10}
seed=${4:-1}
bin="$build/deploy/shrinkrl"
[ -x "$bin" ] || { echo "soak: missing $bin: build first" >&2; exit 1; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
cd "$out"
RANDOM=$seed
name=soak
run=runs/$name
faults=faults.txt
: > "$faults"

launcher=0
start_launcher() {
  "$bin" train --env hopper --algo ppo-mbs --actors 2 --steps 100000000 \
    --batch-steps 2000 --eval-every-steps 20000 --eval-steps 1000 \
    --seed "$seed" --name "$name" --resume-if-exists >> launcher.log 2>&1 &
  launcher=$!
}

# The pid of the process of `binary` (with `flag` on its command line)
# whose working directory is this folder, or nothing.
pid_of() {
  local binary=$1 flag=${2:-} pid
  for pid in $(pgrep -f "$binary" || true); do
    [ "$(readlink "/proc/$pid/cwd" 2>/dev/null)" = "$out" ] || continue
    [ -z "$flag" ] || tr '\0' ' ' < "/proc/$pid/cmdline" | grep -q -- "$flag " || continue
    echo "$pid"
    return
  done
}

t0=$SECONDS
end=$((t0 + minutes * 60))
start_launcher
kills=0
restarts=0
while [ $SECONDS -lt $end ]; do
  sleep $((20 + RANDOM % 41))
  [ $SECONDS -lt $end ] || break
  if ! kill -0 "$launcher" 2>/dev/null; then
    wait "$launcher" || true
    echo "t=$((SECONDS - t0))s launcher had exited; started again" >> "$faults"
    restarts=$((restarts + 1))
    start_launcher
    continue
  fi
  # The high bits: bash's RANDOM is weak in its low ones (seed 1 never
  # drew 0 in 14 kills with `% 4`).
  case $(((RANDOM >> 4) % 4)) in
    0) victim=actor-0; pid=$(pid_of shrinkrl-actor "--actor-id 0") ;;
    1) victim=actor-1; pid=$(pid_of shrinkrl-actor "--actor-id 1") ;;
    2) victim=model-server; pid=$(pid_of shrinkrl-model-server) ;;
    *) victim=learner; pid=$(pid_of shrinkrl-learner) ;;
  esac
  if [ -z "$pid" ]; then
    echo "t=$((SECONDS - t0))s $victim: not running (restarting?); skipped" >> "$faults"
    continue
  fi
  kill -9 "$pid" || true
  kills=$((kills + 1))
  echo "t=$((SECONDS - t0))s kill -9 $victim (pid $pid)" >> "$faults"
  if [ "$victim" = learner ]; then
    wait "$launcher" || true
    restarts=$((restarts + 1))
    start_launcher
  fi
done
kill -INT "$launcher" 2>/dev/null || true
wait "$launcher" || true
wall=$((SECONDS - t0))

eval_rc=0
"$bin" eval "$run" --episodes 5 --seed "$seed" > eval.txt 2>&1 || eval_rc=$?
eval_line=$(grep -m1 '^episodes ' eval.txt || tail -1 eval.txt)
python3 - "$run" <<'EOF' > summary.txt
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1] + "/metrics.csv")))
fallbacks = sum(r["fallback"] == "1" for r in rows)
stale = sum(int(r["stale_steps"] or 0) for r in rows)
print(f"iterations {len(rows)}, env steps {rows[-1]['env_steps'] if rows else 0}, "
      f"PPO-MBS fallbacks {fallbacks}, stale steps dropped {stale}")
EOF
{
  echo "# Soak: $minutes min, seed $seed ($(date -u +%Y-%m-%dT%H:%MZ))"
  echo
  echo "Command: tests/bench/soak.sh $build $out $minutes $seed; wall ${wall} s;"
  echo "$kills kills, $restarts launcher starts after the first."
  echo
  echo "## Faults"
  sed 's/^/- /' "$faults"
  echo
  echo "## Outcome"
  echo "- metrics.csv: $(cat summary.txt)"
  echo "- learner processes that ended cleanly (chunk counters of each):"
  grep -ho 'chunks accepted .*' "$run/logs/learner.log" 2>/dev/null | sed 's/; steps by actor.*//; s/^/  - /' || true
  echo "- children the launcher restarted: $(grep -c 'restarting it' launcher.log || true)"
  echo "- shrinkrl eval of the final checkpoint (exit $eval_rc): $eval_line"
} > report.md
cat report.md
[ "$eval_rc" -eq 0 ]
