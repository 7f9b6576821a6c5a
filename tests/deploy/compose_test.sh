#!/usr/bin/env bash
# Deploy test: the compose file for real with Debian's podman and
# podman-compose. Builds a Debian 12 base image with debootstrap (cached in
# $SHRINKRL_CACHE, default /var/cache/shrinkrl), the runtime image from the
# binaries already built in BUILD_DIR (Dockerfile target runtime-prebuilt),
# brings the stack up on loopback with 2 actors on the example task of
# deploy/examples/ (a task file in the mounted runs folder; mutual TLS and a
# token on every channel, from `shrinkrl credentials`), checks the learner's
# iterations advance with both actors in its batches, scales to 3 actors,
# checks the third joins, kills the learner (compose restarts it and it
# resumes the run), and tears everything down.
#
#   tests/deploy/compose_test.sh BUILD_DIR
#
# Exit 77 (CTest: skipped) where podman cannot run, except with CI=true,
# where that is a failure.
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
. "$src/tests/deploy/test_lib.sh" compose_test
command -v podman >/dev/null || skip "podman is missing (deploy/install-deps.sh deploy)"
command -v podman-compose >/dev/null || skip "podman-compose is missing"
command -v debootstrap >/dev/null || skip "debootstrap is missing"
[ "$(id -u)" -eq 0 ] || skip "needs root (rootful podman with runc and cgroupfs)"

# The file validates with Debian 12's docker-compose 1.29 as it stands (no
# variable set: every one has a default, so no "not set" warning either).
command -v docker-compose >/dev/null || skip "docker-compose is missing (deploy/install-deps.sh deploy)"
if ! out=$(env -u SHRINKRL_LEARNER_FLAGS -u SHRINKRL_TLS_FLAGS \
             -u SHRINKRL_SERVER_TLS_FLAGS -u SHRINKRL_CLIENT_TLS_FLAGS docker-compose -f "$src/deploy/compose.yaml" config -q 2>&1) ||
   [ -n "$out" ]; then
  say "FAIL: docker-compose config -q: $out"; exit 1
fi
say "docker-compose $(docker-compose version --short) validates deploy/compose.yaml"

work=$(mktemp -d /tmp/shrinkrl-compose.XXXXXX)
project=shrinkrl-test-$$
. "$src/tests/deploy/containers_lib.sh"
podman_conf "$work"
compose() { "$src/deploy/podman-compose" -p "$project" -f "$src/deploy/compose.yaml" "$@"; }
dump() {
  for c in $(podman ps -a --format '{{.Names}}' | grep "^${project}_" || true); do
    echo "--- podman logs $c (last 20 lines)"; podman logs --tail 20 "$c" 2>&1 || true
  done
}
cleanup() {
  compose down -t 5 >/dev/null 2>&1 || true
  podman ps -aq --filter "label=io.podman.compose.project=$project" |
    xargs -r podman rm -f >/dev/null 2>&1 || true
  [ -n "${KEEP:-}" ] || rm -rf "$work"
}
trap cleanup EXIT

# The runtime image from the host's binaries.
image=localhost/shrinkrl:test-$$
runtime_image "$src" "$build" "$work" "$image"

read -r learner_port model_port < <(free_ports 2)
mkdir -m 777 "$work/runs"
# Every channel under mutual TLS with a token, from files under /runs/tls
# (the container sees the host's $work/runs as /runs).
"$build/deploy/shrinkrl" credentials "$work/runs/tls" > "$work/credentials.txt"
flags() { grep "($1)" "$work/credentials.txt" | sed 's/^[^:]*: //; s#'"$work"'/runs#/runs#g'; }
export SHRINKRL_TLS_FLAGS=$(flags SHRINKRL_TLS_FLAGS) \
  SHRINKRL_SERVER_TLS_FLAGS=$(flags SHRINKRL_SERVER_TLS_FLAGS) \
  SHRINKRL_CLIENT_TLS_FLAGS=$(flags SHRINKRL_CLIENT_TLS_FLAGS)
[ -n "$SHRINKRL_TLS_FLAGS" ] || { say "FAIL: shrinkrl credentials printed no flags"; exit 1; }
# The files are 0600: they belong to the image's user.
chown -R "$(podman run --rm --network host "$image" id -u)" "$work/runs/tls"
# A task that is not built in, from the runs folder the containers mount.
mkdir -p "$work/runs/tasks"
cp -r "$src/deploy/examples/point_reach" "$work/runs/tasks/"
chown -R "$(podman run --rm --network host "$image" id -u)" "$work/runs/tasks"
export SHRINKRL_TASK_FLAGS="--task=/runs/tasks/point_reach/point_reach.textproto"
export SHRINKRL_IMAGE=$image SHRINKRL_RUNS=$work/runs SHRINKRL_ENV=point_reach \
  SHRINKRL_ALGO=ppo-mbs SHRINKRL_STEPS=10000000 SHRINKRL_NAME=ct \
  SHRINKRL_ACTORS=2 LEARNER_PORT=$learner_port MODEL_SERVER_PORT=$model_port \
  SHRINKRL_LEARNER_FLAGS="--batch-steps 1000 --inner-iters 3 --eval-steps 0"
compose up -d > "$work/up.log" 2>&1 || { cat "$work/up.log"; dump; exit 1; }
say "stack up with mutual TLS and a token: learner on 127.0.0.1:$learner_port, model server on :$model_port"

iterations() {
  local f=$work/runs/ct/metrics.csv
  [ -f "$f" ] && echo $(($(wc -l < "$f") - 1)) || echo 0
}
learner_log() { podman logs "${project}_learner_1" 2>&1; }

# The compose health checks themselves (podman runs them on demand here:
# its timers need systemd).
wait_for 60 "healthy model server" podman healthcheck run "${project}_model-server_1"
wait_for 60 "healthy learner" podman healthcheck run "${project}_learner_1"
wait_for 180 "3 iterations" bash -c "[ \$(( \$(wc -l < '$work/runs/ct/metrics.csv') - 1 )) -ge 3 ]"
learner_log | grep -E "batch of version [0-9]+: [0-9]+ steps from actors 0=[0-9]+ 1=[0-9]+$" >/dev/null ||
  { say "FAIL: no batch with both actors"; dump; exit 1; }
learner_log | grep "(mutual TLS, token; run" >/dev/null ||
  { say "FAIL: the learner does not serve mutual TLS with a token"; dump; exit 1; }
# A client without the credentials gets nothing but the handshake failure.
if "$build/deploy/shrinkrl" health "127.0.0.1:$learner_port" --timeout 2 >/dev/null 2>&1; then
  say "FAIL: a plaintext health check reached the TLS learner"; exit 1
fi
say "$(iterations) iterations, both actors in the batches"

# Scale out: podman-compose 1.0 reads the replicas from SHRINKRL_ACTORS.
export SHRINKRL_ACTORS=3
compose up -d > "$work/up3.log" 2>&1 || true
wait_for 60 "third actor" bash -c "podman logs '${project}_learner_1' 2>&1 | grep -q 'actor 2 subscribed'"
before=$(iterations)
wait_for 120 "batch with the third actor" bash -c \
  "podman logs '${project}_learner_1' 2>&1 | grep -Eq 'steps from actors 0=[0-9]+ 1=[0-9]+ 2=[0-9]+$'"
wait_for 60 "iterations after scaling" bash -c \
  "[ \$(( \$(wc -l < '$work/runs/ct/metrics.csv') - 1 )) -gt $before ]"
say "3 actors: $(iterations) iterations"

# The learner's process killed from the host (`podman kill` would count as
# a stop by the user, which no restart policy undoes): compose starts it
# again (restart: on-failure) and it continues the run from its newest
# checkpoint (--resume-if-exists).
kill -9 "$(podman inspect --format '{{.State.Pid}}' "${project}_learner_1")"
before=$(iterations)
wait_for 120 "learner resumed after kill -9" bash -c \
  "podman logs '${project}_learner_1' 2>&1 | grep -q 'resuming /runs/ct after iteration'"
wait_for 120 "iterations after the learner's restart" bash -c \
  "[ \$(( \$(wc -l < '$work/runs/ct/metrics.csv') - 1 )) -gt $before ]"
say "learner killed, restarted and resumed: $(iterations) iterations"

compose down -t 10 > "$work/down.log" 2>&1
left=$(podman ps -aq --filter "label=io.podman.compose.project=$project" | wc -l)
[ "$left" -eq 0 ] || { say "FAIL: $left containers left after down"; exit 1; }
podman rmi "$image" >/dev/null 2>&1 || true
say "PASS"
