#!/usr/bin/env bash
# Deploy test: deploy/stack.yaml for real on Docker Swarm, with Debian's
# docker.io. Starts a dockerd of its own (tests/deploy/engine_lib.sh: data,
# exec root, pid file and socket in a temporary folder; no iptables, no
# bridge, overlay2 storage), makes it a one-node swarm on 127.0.0.1, loads
# the runtime image built from the binaries in BUILD_DIR
# (tests/deploy/containers_lib.sh, as compose_test.sh),
# and runs docs/deploy.md's "Docker Swarm" recipe: node label, secrets from
# `shrinkrl credentials` (mutual TLS and a token on every channel), `docker
# stack deploy` with 2 actor replicas. It checks the learner's iterations
# advance with both replicas in its batches, scales the actors to 3
# (`docker service scale`), kills one actor's process from the host (kill
# -9), sees Swarm start a new task in its slot and the new actor contribute,
# then removes the stack, leaves the swarm and stops the daemon by its pid.
# On any exit it leaves no process, mount or folder of its own behind.
#
#   tests/deploy/swarm_test.sh BUILD_DIR
#
# Exit 77 (CTest: skipped) where it cannot run, except with CI=true, where
# that is a failure.
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
. "$src/tests/deploy/test_lib.sh" swarm_test
. "$src/tests/deploy/engine_lib.sh"
engine_require

work=$(mktemp -d /tmp/shrinkrl-swarm.XXXXXX)
engine_init "$work"
docker() { dk node "$@"; }
stack=shrinkrl
image=localhost/shrinkrl:test-$$
cleanup() {
  set +e
  if [ -n "${engine_pid[node]:-}" ] && alive "${engine_pid[node]}"; then
    say "cleanup: stack"
    timeout 60 "$docker_bin" -H "unix://$work/node/docker.sock" stack rm "$stack" >/dev/null 2>&1
    local until=$((SECONDS + 30))
    while [ -n "$(timeout 10 "$docker_bin" -H "unix://$work/node/docker.sock" ps -aq 2>/dev/null)" ] &&
          [ $SECONDS -lt $until ]; do sleep 0.5; done
  fi
  engine_cleanup
  podman rmi "$image" >/dev/null 2>&1
  [ -n "${KEEP:-}" ] || rm -rf "$work"
  say "cleanup done"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

dump() {
  local s c
  for s in $(docker service ls -q 2>/dev/null); do
    echo "--- docker service ps $s"; docker service ps --no-trunc "$s" 2>&1 | cut -c1-200
  done
  for c in $(docker ps -aq 2>/dev/null); do
    echo "--- docker logs $(docker inspect -f '{{.Name}}' "$c") (last 20 lines)"
    docker logs --tail 20 "$c" 2>&1
  done
  echo "--- dockerd.log (last 20 lines)"; tail -20 "$work/node/dockerd.log"
}
wait_guard() {
  alive "${engine_pid[node]}" || fail "dockerd (pid ${engine_pid[node]}) exited"
}

# The daemon, all of its state under $work (tests/deploy/engine_lib.sh).
engine_start node

# The runtime image, built with podman as in compose_test.sh, then loaded,
# in one layer (the smallest `podman save`).
. "$src/tests/deploy/containers_lib.sh"
podman_conf "$work"
runtime_image "$src" "$build" "$work" "$image" --squash-all
podman save -q -o "$work/image.tar" "$image" >/dev/null
podman rmi "$image" >/dev/null 2>&1 || true
docker load -q -i "$work/image.tar" >/dev/null
rm -f "$work/image.tar"
say "image loaded into dockerd"

# docs/deploy.md "Docker Swarm", on one node and on loopback.
read -r swarm_port learner_port model_port < <(free_ports 3)
docker swarm init --advertise-addr 127.0.0.1 --listen-addr "127.0.0.1:$swarm_port" \
  --data-path-addr 127.0.0.1 > /dev/null
# The routing mesh serves published ports, which services on the host
# network have none of; without it no VXLAN port (UDP 4789) is open.
# The node builds the ingress sandbox (and opens the port) after init
# returns, also after the removal: wait for the network to be gone from
# the node, and then for the port to be closed.
echo y | docker network rm ingress > /dev/null
ingress_gone() {
  ! docker network ls --format '{{.Name}}' | grep -x ingress > /dev/null &&
    ! ss -Hlnu | grep ':4789 ' > /dev/null
}
wait_for 30 "ingress network gone and VXLAN port closed" ingress_gone
docker node update --label-add shrinkrl.learner=true "$(docker info -f '{{.Swarm.NodeID}}')" > /dev/null
"$build/deploy/shrinkrl" credentials "$work/tls" > /dev/null
mkdir "$work/runs" && chown 999 "$work/runs"
export SHRINKRL_IMAGE=$image SHRINKRL_TLS_DIR=$work/tls SHRINKRL_RUNS=$work/runs \
  SHRINKRL_ENV=hopper SHRINKRL_ALGO=ppo-mbs SHRINKRL_STEPS=10000000 SHRINKRL_NAME=st \
  SHRINKRL_ACTORS=2 LEARNER_PORT=$learner_port MODEL_SERVER_PORT=$model_port \
  SHRINKRL_LEARNER_FLAGS="--batch-steps 1000 --inner-iters 3 --eval-steps 0"
docker stack deploy --resolve-image never -c "$src/deploy/stack.yaml" "$stack" \
  > "$work/deploy.log" 2>&1 || { cat "$work/deploy.log"; fail "docker stack deploy"; }
# Every key of the stack file means something to Swarm.
if grep -i "ignoring\|unsupported" "$work/deploy.log"; then fail "docker stack deploy ignored part of deploy/stack.yaml"; fi
# Loopback only: every socket the daemon (or the kernel for it) listens on.
open=$(ss -Hltnup | grep -E 'dockerd|containerd|:4789 ' | awk '{print $5}' | grep -vE '^(127\.0\.0\.1|\[::1\]):' || true)
[ -z "$open" ] || fail "the swarm listens beyond loopback: $open"
say "swarm on 127.0.0.1:$swarm_port, stack deployed: learner on 127.0.0.1:$learner_port, model server on :$model_port"

# The running containers of a service.
service_containers() { docker ps -q --filter "label=com.docker.swarm.service.name=${stack}_$1"; }
learner_log() { docker logs "$(service_containers learner | sed -n 1p)" 2>&1; }
healthy() {
  local c; c=$(service_containers "$1" | sed -n 1p)
  [ -n "$c" ] && [ "$(docker inspect -f '{{.State.Health.Status}}' "$c")" = healthy ]
}
iterations() {
  local f=$work/runs/st/metrics.csv
  if [ -f "$f" ]; then echo $(($(wc -l < "$f") - 1)); else echo 0; fi
}
more_iterations_than() { [ "$(iterations)" -gt "$1" ]; }
replicas() { [ "$(docker service ls --filter "name=${stack}_actor" --format '{{.Replicas}}')" = "$1" ]; }
# batch_with SINCE ID...: a batch line of the learner's log after line SINCE
# with steps from exactly these actors.
batch_with() {
  local since=$1; shift
  local want; want="steps from actors$(printf ' %s=[0-9]+' "$@")\$"
  learner_log | tail -n "+$((since + 1))" | grep -E "batch of version [0-9]+: [0-9]+ $want" > /dev/null
}

wait_for 120 "healthy model server (its stack health check)" healthy model-server
wait_for 120 "healthy learner (its stack health check)" healthy learner
wait_for 180 "3 iterations" more_iterations_than 2
wait_for 30 "batch with both actor replicas" batch_with 0 0 1
learner_log | grep "(mutual TLS, token; run" > /dev/null ||
  fail "the learner does not serve mutual TLS with a token"
if "$build/deploy/shrinkrl" health "127.0.0.1:$learner_port" --timeout 2 >/dev/null 2>&1; then
  fail "a plaintext health check reached the TLS learner"
fi
say "$(iterations) iterations, both replicas in the batches"

# Scale out.
mark=$(learner_log | wc -l)
docker service scale --detach "${stack}_actor=3" > /dev/null
wait_for 90 "3/3 actor replicas" replicas 3/3
before=$(iterations)
wait_for 90 "batch with the third replica" batch_with "$mark" 0 1 2
wait_for 60 "iterations after scaling" more_iterations_than "$before"
say "scaled to 3 actors: $(iterations) iterations"

# One actor's process killed from the host (a crash, as Swarm sees it:
# exit 137). Its container's host name names its slot, and the learner's
# log line for that host name its actor id.
victim=$(service_containers actor | sed -n 1p)
host=$(docker inspect -f '{{.Config.Hostname}}' "$victim")
pid=$(docker inspect -f '{{.State.Pid}}' "$victim")
subscribed_id() { learner_log | sed -n "s/.*actor \([0-9]*\) subscribed ($1 pid .*/\1/p" | tail -1; }
killed=$(subscribed_id "$host")
[ -n "$killed" ] || fail "no actor subscribed from $host"
mark=$(learner_log | wc -l)
kill -KILL "$pid"
say "killed $host (actor $killed, pid $pid on the host)"
replacement() {
  local c
  for c in $(service_containers actor); do
    [ "$c" != "$victim" ] && [ "$(docker inspect -f '{{.Config.Hostname}}' "$c")" = "$host" ] && return 0
  done
  return 1
}
wait_for 60 "new task in $host's slot" replacement
docker service ps --no-trunc --format '{{.Error}}' "${stack}_actor" | grep "non-zero exit (137)" > /dev/null ||
  fail "Swarm does not list the killed task as failed with exit 137"
new_id() {
  local id; id=$(learner_log | tail -n "+$((mark + 1))" |
    sed -n "s/.*actor \([0-9]*\) subscribed ($host pid .*/\1/p" | tail -1)
  [ -n "$id" ] && [ "$id" != "$killed" ] && echo "$id"
}
wait_for 60 "actor subscribed from the replacement in $host" new_id
fresh=$(new_id)
live=$(for i in 0 1 2 "$fresh"; do [ "$i" = "$killed" ] || echo "$i"; done | sort -n)
before=$(iterations)
# shellcheck disable=SC2086 # live is a list of ids
wait_for 90 "batch with the replacement (actor $fresh) and the other two, without actor $killed" \
  batch_with "$mark" $live
wait_for 60 "iterations after the replacement" more_iterations_than "$before"
say "Swarm replaced $host: actor $fresh contributes, $(iterations) iterations"

# Down: stack, swarm, daemon; nothing of them stays.
docker stack rm "$stack" > /dev/null
no_containers() { [ -z "$(docker ps -aq)" ]; }
wait_for 60 "empty daemon after stack rm" no_containers
[ -z "$(docker secret ls -q)" ] || fail "secrets left after stack rm"
docker swarm leave --force > /dev/null
[ -n "$engine_had_gwbridge" ] || docker network rm docker_gwbridge > /dev/null
engine_stop node
engine_check_gone
say "PASS"
