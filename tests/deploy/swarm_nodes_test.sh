#!/usr/bin/env bash
# Deploy test: deploy/stack.yaml on a Docker Swarm of three nodes on one
# machine. Each node is a Debian docker.io engine of its own
# (tests/deploy/engine_lib.sh) in a network namespace of its own, the
# namespaces joined by veth pairs on a bridge in a fifth namespace
# (10.78.0.0/24, addresses of this test's choosing inside namespaces it
# made): n0 is the manager, labelled shrinkrl.learner=true, and runs the
# learner and the model server; n1 and n2 are workers and run only the
# actors (deploy/stack.workers.yaml); x is on the same wire and in no
# swarm. It runs docs/deploy.md's "Several nodes" recipe and checks, each
# with a bounded wait:
#   - iterations advance with actors on both workers in the batches;
#   - a plaintext client from x is refused by the learner (mutual TLS and
#     the token, from Swarm secrets, on every node);
#   - `docker service scale` puts a third actor on a worker and it
#     contributes;
#   - `docker node update --availability drain n1` moves n1's actors to n2
#     and the run carries on with them;
#   - n2's link cut (the machine gone): the manager marks n2 down, Swarm
#     starts its actors on n1, the learner logs the lost ones and carries on
#     with the new ones;
#   - every iteration's batch has its full --batch-steps;
# then removes the stack, leaves the swarm, stops the engines and deletes
# the namespaces. On any exit, interrupted too, it leaves no process, mount,
# namespace, link or folder of its own behind.
#
#   tests/deploy/swarm_nodes_test.sh BUILD_DIR
#
# Exit 77 (CTest: skipped) where it cannot run, except with CI=true, where
# that is a failure.
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
. "$src/tests/deploy/test_lib.sh" swarm_nodes_test
. "$src/tests/deploy/engine_lib.sh"
engine_require
command -v ip >/dev/null || skip "iproute2 is missing"

work=$(mktemp -d /tmp/shrinkrl-swarm-nodes.XXXXXX)
engine_init "$work"
tag=$$
sw=shrl$tag-sw nodes=(n0 n1 n2)
ns() { echo "shrl$tag-$1"; }
declare -A addr=([n0]=10.78.0.1 [n1]=10.78.0.2 [n2]=10.78.0.3 [x]=10.78.0.9)
stack=shrinkrl
image=localhost/shrinkrl:test-$$
cleanup() {
  set +e
  say "cleanup"
  engine_cleanup
  for n in "${nodes[@]}" x; do ip netns del "$(ns "$n")" 2>/dev/null; done
  ip netns del "$sw" 2>/dev/null
  podman rmi "$image" >/dev/null 2>&1
  [ -n "${KEEP:-}" ] || rm -rf "$work"
  say "cleanup done"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

manager() { dk n0 "$@"; }
dump() {
  local s c n
  manager node ls 2>&1
  for s in $(manager service ls -q 2>/dev/null); do
    echo "--- docker service ps $s"; manager service ps --no-trunc "$s" 2>&1 | cut -c1-200
  done
  for c in $(manager ps -aq --filter "label=com.docker.swarm.service.name=${stack}_learner" 2>/dev/null); do
    echo "--- learner (last 30 lines)"; manager logs --tail 30 "$c" 2>&1
  done
  for n in "${nodes[@]}"; do
    echo "--- $n dockerd.log (last 10 lines)"; tail -10 "$work/$n/dockerd.log"
  done
}

# The wire: a bridge in namespace $sw, one veth pair from it to each host.
ip netns add "$sw"
ip -n "$sw" link set lo up
ip -n "$sw" link add br0 type bridge
ip -n "$sw" link set br0 up
for n in "${nodes[@]}" x; do
  ip netns add "$(ns "$n")"
  ip -n "$(ns "$n")" link set lo up
  ip link add eth0 netns "$(ns "$n")" type veth peer name "p-$n" netns "$sw"
  ip -n "$sw" link set "p-$n" master br0 up
  ip -n "$(ns "$n")" addr add "${addr[$n]}/24" dev eth0
  ip -n "$(ns "$n")" link set eth0 up
done
say "namespaces up: ${nodes[*]} and x on a bridge in $sw"

for n in "${nodes[@]}"; do engine_start "$n" "$(ns "$n")"; done

# The runtime image, built with podman as in swarm_test.sh, loaded into
# every engine (a real several-node swarm pulls it from a registry).
. "$src/tests/deploy/containers_lib.sh"
podman_conf "$work"
runtime_image "$src" "$build" "$work" "$image" --squash-all
podman save -q -o "$work/image.tar" "$image" >/dev/null
podman rmi "$image" >/dev/null 2>&1 || true
for n in "${nodes[@]}"; do dk "$n" load -q -i "$work/image.tar" >/dev/null; done
say "image ($(du -m "$work/image.tar" | cut -f1) MiB) loaded into ${nodes[*]}"
rm -f "$work/image.tar"

# docs/deploy.md "Several nodes". Without the routing mesh (services on
# the host network publish no ports) the swarm needs no overlay. A 2 s
# dispatcher heartbeat finds a lost node in seconds (default 5 s).
manager swarm init --advertise-addr "${addr[n0]}" --dispatcher-heartbeat 2s > /dev/null
echo y | manager network rm ingress > /dev/null
token=$(manager swarm join-token -q worker)
for n in n1 n2; do
  dk "$n" swarm join --advertise-addr "${addr[$n]}" --token "$token" "${addr[n0]}:2377" > /dev/null
done
ready_nodes() { [ "$(manager node ls --format '{{.Status}}' | grep -c Ready)" = 3 ]; }
wait_for 60 "3 ready nodes" ready_nodes
manager node update --label-add shrinkrl.learner=true n0 > /dev/null
"$build/deploy/shrinkrl" credentials "$work/tls" --host "${addr[n0]}" > /dev/null
mkdir "$work/runs" && chown 999 "$work/runs"
learner_port=50051
export SHRINKRL_IMAGE=$image SHRINKRL_TLS_DIR=$work/tls SHRINKRL_RUNS=$work/runs \
  SHRINKRL_ENV=hopper SHRINKRL_ALGO=ppo-mbs SHRINKRL_STEPS=10000000 SHRINKRL_NAME=sn \
  SHRINKRL_ACTORS=2 SHRINKRL_LEARNER_HOST=${addr[n0]} LEARNER_PORT=$learner_port \
  SHRINKRL_LEARNER_FLAGS="--batch-steps 1000 --inner-iters 3 --eval-steps 0"
manager stack deploy --resolve-image never -c "$src/deploy/stack.yaml" \
  -c "$src/deploy/stack.workers.yaml" "$stack" > "$work/deploy.log" 2>&1 ||
  { cat "$work/deploy.log"; fail "docker stack deploy"; }
if grep -i "ignoring\|unsupported" "$work/deploy.log"; then fail "docker stack deploy ignored part of the stack files"; fi
say "swarm of ${nodes[*]}, stack deployed: learner on ${addr[n0]}:$learner_port"

learner_log() {
  manager logs "$(manager ps -q --filter "label=com.docker.swarm.service.name=${stack}_learner" | sed -n 1p)" 2>&1
}
healthy() {
  local c; c=$(manager ps -q --filter "label=com.docker.swarm.service.name=${stack}_$1" | sed -n 1p)
  [ -n "$c" ] && [ "$(manager inspect -f '{{.State.Health.Status}}' "$c")" = healthy ]
}
iterations() {
  local f=$work/runs/sn/metrics.csv
  if [ -f "$f" ]; then echo $(($(wc -l < "$f") - 1)); else echo 0; fi
}
more_iterations_than() { [ "$(iterations)" -gt "$1" ]; }
# The actor tasks running on NODE, one per line, as "slot node".
running_on() {
  manager service ps --filter desired-state=running --format '{{.Name}} {{.Node}} {{.CurrentState}}' \
    "${stack}_actor" | awk -v n="$1" '$2 == n && $3 == "Running" {sub(/.*\./, "", $1); print $1, $2}'
}
count_on() { running_on "$1" | grep -c . || true; }
actors_are() {  # actors_are N0 N1 N2: that many running actor tasks on each node
  [ "$(count_on n0)" = "$1" ] && [ "$(count_on n1)" = "$2" ] && [ "$(count_on n2)" = "$3" ]
}
# The ids the learner gave the actors that subscribed after log line SINCE
# from NODE (their host names are actor-SLOT.NODE), one per line.
ids_from() {
  learner_log | tail -n "+$(($1 + 1))" |
    sed -n "s/.*actor \([0-9]*\) subscribed (actor-[0-9]*\.$2 pid .*/\1/p" | sort -n
}
# batch_with SINCE ID...: a batch line after log line SINCE with steps from
# exactly these actors.
batch_with() {
  local since=$1; shift
  local sorted; mapfile -t sorted < <(printf '%s\n' "$@" | sort -n)
  local want; want="steps from actors$(printf ' %s=[0-9]+' "${sorted[@]}")\$"
  learner_log | tail -n "+$((since + 1))" | grep -E "batch of version [0-9]+: [0-9]+ $want" > /dev/null
}
has_ids() {  # has_ids SINCE NODE N: N actors from NODE subscribed after SINCE
  [ "$(ids_from "$1" "$2" | grep -c .)" -ge "$3" ]
}

wait_for 180 "healthy model server on n0" healthy model-server
wait_for 120 "healthy learner on n0" healthy learner
wait_for 60 "one actor on each worker" actors_are 0 1 1
wait_for 60 "an actor from each worker subscribed" has_ids 0 n1 1
wait_for 60 "an actor from each worker subscribed" has_ids 0 n2 1
wait_for 180 "3 iterations" more_iterations_than 2
# shellcheck disable=SC2046 # lists of ids
wait_for 60 "batch with the actors of n1 and n2" batch_with 0 $(ids_from 0 n1) $(ids_from 0 n2)
learner_log | grep "(mutual TLS, token; run" > /dev/null ||
  fail "the learner does not serve mutual TLS with a token"
say "$(iterations) iterations, actors $(ids_from 0 n1 | paste -sd,) on n1 and $(ids_from 0 n2 | paste -sd,) on n2 in the batches"

# A client on the wire that is not part of the swarm is refused: in
# plaintext and without a client certificate in the TLS handshake, with
# the certificates but without the token at its first call. With all the
# credentials it is answered (the health service needs no token,
# docs/SECURITY.md).
in_x() { nsenter "--net=/run/netns/$(ns x)" "$@"; }
at=${addr[n0]}:$learner_port
if in_x "$build/deploy/shrinkrl" health "$at" --timeout 5 >/dev/null 2>&1; then
  fail "a plaintext health check from x reached the learner"
fi
if in_x "$build/deploy/shrinkrl" health "$at" --timeout 5 --tls-ca="$work/tls/ca.pem" >/dev/null 2>&1; then
  fail "a health check from x without a client certificate reached the learner"
fi
tls=(--tls-ca="$work/tls/ca.pem" --tls-cert="$work/tls/cert.pem" --tls-key="$work/tls/key.pem")
in_x "$build/deploy/shrinkrl" health "$at" --timeout 5 "${tls[@]}" >/dev/null ||
  fail "a health check from x with the certificates was not answered"
mark=$(learner_log | wc -l)
in_x timeout 30 "$build/deploy/shrinkrl-actor" --env hopper --learner "$at" "${tls[@]}" \
  --give-up-after 20 > "$work/x-actor.log" 2>&1 &
x_actor=$!
refused_x() {
  learner_log | tail -n "+$((mark + 1))" |
    grep "refused a call without the right token from ipv4:${addr[x]}:" > /dev/null
}
wait_for 30 "the learner's refusal of x's actor without the token" refused_x
kill "$x_actor" 2>/dev/null || true
wait "$x_actor" 2>/dev/null || true
if learner_log | tail -n "+$((mark + 1))" | grep "subscribed" > /dev/null; then
  fail "x's actor without the token subscribed"
fi
say "from x: plaintext, no client certificate and no token refused; the credentials answered"

# Scale out: the third actor goes to a worker.
mark=$(learner_log | wc -l)
manager service scale --detach "${stack}_actor=3" > /dev/null
third() { actors_are 0 2 1 || actors_are 0 1 2; }
wait_for 90 "a third actor on a worker" third
before=$(iterations)
all_ids() { for n in n1 n2; do ids_from 0 "$n"; done; }
three_ids() { [ "$(all_ids | grep -c .)" -ge 3 ]; }
wait_for 60 "a third actor subscribed" three_ids
# shellcheck disable=SC2046
wait_for 90 "batch with the three actors" batch_with "$mark" $(all_ids)
wait_for 60 "iterations after scaling" more_iterations_than "$before"
say "scaled to 3: actors on n1 $(count_on n1), on n2 $(count_on n2); $(iterations) iterations"

# Drain n1: its actors move to n2.
mark=$(learner_log | wc -l)
moved=$(count_on n1)
manager node update --availability drain n1 > /dev/null
wait_for 90 "n1's actors moved to n2" actors_are 0 0 3
wait_for 60 "the moved actors subscribed from n2" has_ids "$mark" n2 "$moved"
before=$(iterations)
on_n2() { learner_log | sed -n "s/.*actor \([0-9]*\) subscribed (actor-[0-9]*\.n2 pid .*/\1/p"; }
# The learner's live actors: all of n2's, the older ones and the moved.
# shellcheck disable=SC2046
wait_for 90 "batch with the three actors on n2" batch_with "$mark" $(on_n2 | sort -n | tail -3)
wait_for 60 "iterations after the drain" more_iterations_than "$before"
manager node update --availability active n1 > /dev/null
say "drained n1: 3 actors on n2, $(iterations) iterations"

# n2's link cut: the machine is gone. Swarm starts its actors on n1; the
# learner drops n2's actors and carries on with the new ones.
mark=$(learner_log | wc -l)
ip -n "$(ns n2)" link set eth0 down
n2_down() { manager node inspect -f '{{.Status.State}}' n2 | grep -x down; }
wait_for 60 "n2 down at the manager" n2_down
wait_for 120 "n2's actors started on n1" actors_are 0 3 0
wait_for 60 "the actors of n1 subscribed" has_ids "$mark" n1 3
before=$(iterations)
# shellcheck disable=SC2046
wait_for 120 "batch with n1's three actors alone" batch_with "$mark" $(ids_from "$mark" n1)
wait_for 60 "iterations after n2 went away" more_iterations_than "$before"
lost() { learner_log | tail -n "+$((mark + 1))" | grep -E "actor [0-9]+ left|took back actor [0-9]+'s grant"; }
wait_for 60 "the learner's log line for n2's lost actors" lost
say "n2 cut off: 3 actors on n1 ($(ids_from "$mark" n1 | paste -sd,)), $(iterations) iterations; the learner: $(lost | sed -n 1p | cut -c1-160)"

# No batch short of its steps: every iteration added at least --batch-steps.
awk -F, 'NR > 1 && $2 - prev < 1000 {print "iteration " $1 ": " $2 - prev " steps"; bad = 1}
         NR > 1 {prev = $2} END {exit bad}' "$work/runs/sn/metrics.csv" ||
  fail "an iteration's batch was short of --batch-steps 1000"

say "disk under $work: $(du -smx "$work" | cut -f1) MiB (image layers and containers; overlay2)"

# Down: stack, swarm, engines; nothing of them stays.
ip -n "$(ns n2)" link set eth0 up
manager stack rm "$stack" > /dev/null
no_containers() {
  local n
  for n in n0 n1; do [ -z "$(dk "$n" ps -aq)" ] || return 1; done
}
wait_for 90 "no containers on n0 and n1 after stack rm" no_containers
for n in n2 n1 n0; do dk "$n" swarm leave --force > /dev/null 2>&1 || true; done
for n in "${nodes[@]}"; do engine_stop "$n"; done
engine_check_gone
say "PASS"
