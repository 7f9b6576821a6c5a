#!/usr/bin/env bash
# Deploy test: actors on other hosts, on one machine. Three network
# namespaces made here stand for three hosts: h0 runs the model server and
# the learner, h1 and h2 one actor each (on the example task of
# deploy/examples/, each host with its own copy), linked to h0 by veth pairs
# (10.77.1.0/24 and 10.77.2.0/24, addresses of this test's choosing inside
# its own namespaces). Training must advance with both remote actors; with
# h2's link down the learner goes on with h1's actor alone; with the link
# back, h2's actor reconnects and contributes again. Namespaces and
# processes are removed on every exit.
#
#   tests/deploy/netns_test.sh BUILD_DIR
#
# Exit 77 (CTest: skipped) without root or iproute2, except with CI=true.
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=$build/deploy
. "$src/tests/deploy/test_lib.sh" netns_test
command -v ip >/dev/null || skip "iproute2 is missing"
[ "$(id -u)" -eq 0 ] || skip "needs root to make network namespaces"

tag=$$
h0=shrl$tag-h0 h1=shrl$tag-h1 h2=shrl$tag-h2
work=$(mktemp -d /tmp/shrinkrl-netns.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  for ns in $h0 $h1 $h2; do ip netns del "$ns" 2>/dev/null || true; done
  [ -n "${KEEP:-}" ] || rm -rf "$work"
}
trap cleanup EXIT
dump() {
  for f in "$work"/*.log; do echo "--- $f (last 15 lines)"; tail -15 "$f"; done
}

for ns in $h0 $h1 $h2; do
  ip netns add "$ns"
  ip -n "$ns" link set lo up
done
for i in 1 2; do
  ns=$h0; [ $i = 1 ] && peer=$h1 || peer=$h2
  ip link add "v$tag-a$i" netns "$h0" type veth peer name "v$tag-b$i" netns "$peer"
  ip -n "$h0" addr add "10.77.$i.1/24" dev "v$tag-a$i"
  ip -n "$peer" addr add "10.77.$i.2/24" dev "v$tag-b$i"
  ip -n "$h0" link set "v$tag-a$i" up
  ip -n "$peer" link set "v$tag-b$i" up
done
say "namespaces up"

cd "$work"
# A task that is not built in (deploy/examples/), from each host's own copy
# of its files, as docs/deploy.md tells users to do.
for host in h0 h1 h2; do
  cp -r "$src/deploy/examples/point_reach" "$work/task-$host"
done
task() { echo "$work/task-$1/point_reach.textproto"; }
ip netns exec "$h0" "$bin/shrinkrl-model-server" --task "$(task h0)" \
  --listen 0.0.0.0:50052 --state-dir ms > model-server.log 2>&1 &
pids+=($!)
ip netns exec "$h0" "$bin/shrinkrl-learner" --task "$(task h0)" --algo ppo-mbs \
  --steps 10000000 --batch-steps 1000 --inner-iters 3 --eval-steps 0 \
  --mbs-horizon 10 --actors 2 --listen 0.0.0.0:50051 \
  --model-server 127.0.0.1:50052 --name nn > learner.log 2>&1 &
pids+=($!)
for i in 1 2; do
  ns=$h1; [ $i = 2 ] && ns=$h2
  ip netns exec "$ns" "$bin/shrinkrl-actor" --task "$(task h$i)" --actor-id $((i - 1)) \
    --learner "10.77.$i.1:50051" > "actor-$((i - 1)).log" 2>&1 &
  pids+=($!)
done

iterations() { echo $(($(wc -l < runs/nn/metrics.csv 2>/dev/null || echo 1) - 1)); }
grows_past() { [ "$(iterations)" -gt "$1" ]; }
batch_line() { grep -Eq "steps from actors $1\$" learner.log; }

wait_for 120 "iterations with both remote actors" batch_line "0=[0-9]+ 1=[0-9]+"
wait_for 60 "3 iterations" grows_past 2
say "$(iterations) iterations with both remote actors"

ip -n "$h2" link set "v$tag-b2" down
say "h2's link down"
# Keepalive ends the lost actor's streams within ~15 s; then its steps are
# granted to the other actor and batches come from actor 0 alone.
wait_for 90 "batch without the cut actor" batch_line "0=[0-9]+"
n=$(iterations)
wait_for 60 "iterations on one actor" grows_past $((n + 1))
say "$(iterations) iterations, going on with actor 0 alone"

ip -n "$h2" link set "v$tag-b2" up
say "h2's link up"
wait_for 90 "actor 1 back" bash -c "[ \$(grep -c 'actor 1 subscribed' learner.log) -ge 2 ]"
n=$(grep -c . learner.log)
wait_for 90 "batch with actor 1 again" bash -c \
  "tail -n +$n learner.log | grep -Eq 'steps from actors 0=[0-9]+ 1=[0-9]+\$'"
say "actor 1 reconnected and contributes again: $(iterations) iterations"
say "PASS"
