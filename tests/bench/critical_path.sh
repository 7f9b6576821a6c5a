#!/usr/bin/env bash
# Issue 37's measurement (docs/PERFORMANCE.md "The critical path"): wall
# time, CPU time of all processes (user + system) and wall / (CPU / cores)
# of 1M-step runs — PPO and PPO-STS on Hopper and HalfCheetah, seed 0,
# distributed with 2 actors and in-process — for a binary before a change
# and one after, run alternately in this one script so that both see the
# same machine. Each run's `metrics.csv` and `eval.csv` (wall-clock columns
# aside) are compared between the two binaries; the table says whether they
# are identical. Resumable at the granularity of runs: results.csv keeps
# the finished ones, an unfinished one is started again from scratch.
#
#   tests/bench/critical_path.sh BEFORE_BIN_DIR AFTER_BIN_DIR [OUT_DIR] [STEPS]
#   (a BIN_DIR holds shrinkrl and the three server binaries, e.g.
#    build/deploy; default OUT_DIR runs/critical-path, STEPS 1000000)
set -euo pipefail
before=${1:?BEFORE_BIN_DIR}
after=${2:?AFTER_BIN_DIR}
out=${3:-runs/critical-path}
steps=${4:-1000000}
for b in "$before" "$after"; do
  [ -x "$b/shrinkrl" ] || { echo "missing $b/shrinkrl" >&2; exit 1; }
done
mkdir -p "$out"
results="$out/results.csv"
[ -f "$results" ] || echo "name,binary,wall_s,cpu_s" > "$results"
cores=$(nproc)

run() {  # NAME BINARY_LABEL BIN_DIR FLAGS...
  local name=$1 label=$2 bin=$3; shift 3
  if grep -q "^$name,$label," "$results"; then return; fi
  rm -rf "${out:?}/$label/$name"
  mkdir -p "$out/$label"
  /usr/bin/time -f "%e %U %S" -o "$out/$label/$name.time" \
    "$bin/shrinkrl" train --steps "$steps" --seed 0 --out "$out/$label" \
    --name "$name" "$@" > "$out/$label/$name.log" 2>&1
  local wall user sys cpu
  read -r wall user sys < "$out/$label/$name.time"
  cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { print u + s }')
  echo "$name,$label,$wall,$cpu" >> "$results"
  echo "$name $label: wall $wall s, cpu $cpu s"
}

for env in hopper halfcheetah; do
  for algo in ppo ppo-sts; do
    for mode in distributed in-process; do
      flags=(--env "$env" --algo "$algo")
      if [ "$mode" = distributed ]; then flags+=(--actors 2); else
        flags+=(--in-process); fi
      name="$env-$algo-$mode"
      run "$name" before "$before" "${flags[@]}"
      run "$name" after "$after" "${flags[@]}"
    done
  done
done

/usr/bin/python3 - "$out" "$cores" <<'PY'
import csv, sys
out, cores = sys.argv[1], int(sys.argv[2])
rows = {(r["name"], r["binary"]): r for r in csv.DictReader(open(f"{out}/results.csv"))}
def same(name):
    def strip(path):
        table = list(csv.reader(open(path)))
        keep = [i for i, h in enumerate(table[0]) if not h.endswith("_s")]
        return [[r[i] for i in keep] for r in table]
    return all(strip(f"{out}/before/{name}/{f}") == strip(f"{out}/after/{name}/{f}")
               for f in ("metrics.csv", "eval.csv"))
print(f"cores: {cores}")
print("| run | wall before (s) | wall after (s) | after / before | CPU before (s) | CPU after (s) | wall / (CPU / cores) before | after | metrics and eval identical |")
print("|---|---|---|---|---|---|---|---|---|")
for name in dict.fromkeys(n for n, _ in rows):
    b, a = rows.get((name, "before")), rows.get((name, "after"))
    if not (b and a):
        continue
    wb, wa, cb, ca = (float(x) for x in (b["wall_s"], a["wall_s"], b["cpu_s"], a["cpu_s"]))
    print(f"| {name} | {wb:.1f} | {wa:.1f} | {wa / wb:.2f} | {cb:.1f} | {ca:.1f} | "
          f"{wb / (cb / cores):.2f} | {wa / (ca / cores):.2f} | {'yes' if same(name) else 'NO'} |")
PY
