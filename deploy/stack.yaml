# The three processes of shrinkrl as a Docker Swarm stack:
#
#   docker stack deploy --resolve-image never -c deploy/stack.yaml shrinkrl
#   docker service scale shrinkrl_actor=4
#
# docs/deploy.md "Docker Swarm" has the whole recipe (secrets, the node
# label, several nodes); tests/deploy/swarm_test.sh runs it on a one-node
# swarm. deploy/compose.yaml does not serve here: `docker stack deploy`
# rejects its `restart:` and health conditions of `depends_on`, and
# ignores `network_mode`.
#
# - the model server and the learner run on the node labelled
#   shrinkrl.learner=true (`docker node update --label-add
#   shrinkrl.learner=true NODE`): together, so that the learner reaches the
#   model server on 127.0.0.1, and where /runs is. The actors are a
#   replicated service on any node.
# - every service is on the node's own network (the predefined `host`
#   network, Swarm's `network_mode: host`); the servers bind
#   SHRINKRL_LEARNER_HOST (learner) and 127.0.0.1 (model server).
# - every channel runs mutual TLS with a token, from Swarm secrets made of
#   the files in SHRINKRL_TLS_DIR: ca.pem, cert.pem, key.pem, token (what
#   `shrinkrl credentials DIR` writes for one node; for several, a
#   certificate naming the learner's node address and 127.0.0.1). Each
#   container sees them in /run/secrets, 0400, owned by the image's user
#   (uid 999).
# - no depends_on: every process waits for and retries its peers itself.
#
# Variables (read by `docker stack deploy` from its environment):
#   SHRINKRL_TLS_DIR   folder with the four files above (required)
#   SHRINKRL_RUNS      absolute folder on the learner's node mounted as /runs,
#                      writable by uid 999 (required)
#   SHRINKRL_IMAGE     image to run (default localhost/shrinkrl:latest; on
#                      several nodes one that every node can pull)
#   SHRINKRL_ENV / SHRINKRL_ALGO / SHRINKRL_STEPS / SHRINKRL_SEED / SHRINKRL_NAME
#   SHRINKRL_ACTORS    actor replicas at deploy, and actors the learner
#                      waits for before its first batch (2)
#   SHRINKRL_LEARNER_FLAGS  more `shrinkrl train` flags for the learner
#   SHRINKRL_LEARNER_HOST   the learner node's address: the learner listens
#                      on it and actors connect to it (127.0.0.1: one node)
#   LEARNER_PORT / MODEL_SERVER_PORT (50051 / 50052)

version: "3.8"

x-common: &common
  image: ${SHRINKRL_IMAGE:-localhost/shrinkrl:latest}
  networks: [hostnet]
  stop_grace_period: 10s

x-secrets: &secrets
  - {source: ca, target: ca.pem, uid: "999", gid: "999", mode: 0400}
  - {source: cert, target: cert.pem, uid: "999", gid: "999", mode: 0400}
  - {source: key, target: key.pem, uid: "999", gid: "999", mode: 0400}
  - {source: token, target: token, uid: "999", gid: "999", mode: 0400}

services:
  model-server:
    <<: *common
    command: >-
      shrinkrl-model-server --env=${SHRINKRL_ENV:-hopper}
      --listen=127.0.0.1:${MODEL_SERVER_PORT:-50052}
      --state-dir=/runs/${SHRINKRL_NAME:-swarm}-model-server
      --seed=${SHRINKRL_SEED:-0}
      --tls-cert=/run/secrets/cert.pem --tls-key=/run/secrets/key.pem
      --auth-token-file=/run/secrets/token --tls-client-ca=/run/secrets/ca.pem
    volumes:
      - ${SHRINKRL_RUNS:?set SHRINKRL_RUNS to an absolute folder on the learner node}:/runs
    secrets: *secrets
    healthcheck:
      test: ["CMD", "shrinkrl", "health", "127.0.0.1:${MODEL_SERVER_PORT:-50052}",
             "--tls-ca=/run/secrets/ca.pem", "--tls-cert=/run/secrets/cert.pem",
             "--tls-key=/run/secrets/key.pem", "--auth-token-file=/run/secrets/token"]
      interval: 5s
      timeout: 5s
      retries: 12
    deploy:
      placement:
        constraints: [node.labels.shrinkrl.learner == true]
      restart_policy:
        condition: any

  learner:
    <<: *common
    # The learner writes /runs/<name>. One that dies is started again and
    # continues from its newest checkpoint (--resume-if-exists); one that
    # finished exits 0 and stays down.
    command: >-
      shrinkrl-learner --resume-if-exists --env=${SHRINKRL_ENV:-hopper}
      --algo=${SHRINKRL_ALGO:-ppo-mbs} --steps=${SHRINKRL_STEPS:-100000}
      --seed=${SHRINKRL_SEED:-0} --actors=${SHRINKRL_ACTORS:-2}
      --out=/runs --name=${SHRINKRL_NAME:-swarm}
      --listen=${SHRINKRL_LEARNER_HOST:-127.0.0.1}:${LEARNER_PORT:-50051}
      --model-server=127.0.0.1:${MODEL_SERVER_PORT:-50052}
      --tls-cert=/run/secrets/cert.pem --tls-key=/run/secrets/key.pem
      --auth-token-file=/run/secrets/token --tls-client-ca=/run/secrets/ca.pem
      --tls-ca=/run/secrets/ca.pem ${SHRINKRL_LEARNER_FLAGS:-}
    volumes:
      - ${SHRINKRL_RUNS:?set SHRINKRL_RUNS to an absolute folder on the learner node}:/runs
    secrets: *secrets
    healthcheck:
      test: ["CMD", "shrinkrl", "health", "${SHRINKRL_LEARNER_HOST:-127.0.0.1}:${LEARNER_PORT:-50051}",
             "--tls-ca=/run/secrets/ca.pem", "--tls-cert=/run/secrets/cert.pem",
             "--tls-key=/run/secrets/key.pem", "--auth-token-file=/run/secrets/token"]
      interval: 5s
      timeout: 5s
      retries: 12
    deploy:
      placement:
        constraints: [node.labels.shrinkrl.learner == true]
      restart_policy:
        condition: on-failure
        max_attempts: 3

  actor:
    <<: *common
    # The container's host name names its slot and node in the learner's
    # log ("actor 3 subscribed (actor-2.node1 pid 1)"; the learner quotes
    # 40 bytes of it); ids come from the learner.
    hostname: "actor-{{.Task.Slot}}.{{.Node.Hostname}}"
    command: >-
      shrinkrl-actor --env=${SHRINKRL_ENV:-hopper}
      --learner=${SHRINKRL_LEARNER_HOST:-127.0.0.1}:${LEARNER_PORT:-50051}
      --seed=${SHRINKRL_SEED:-0}
      --tls-cert=/run/secrets/cert.pem --tls-key=/run/secrets/key.pem
      --auth-token-file=/run/secrets/token --tls-ca=/run/secrets/ca.pem
    secrets: *secrets
    deploy:
      mode: replicated
      replicas: ${SHRINKRL_ACTORS:-2}
      # An actor exits 0 when the run is over; anything else (a crash, a
      # kill) makes Swarm start a new task in its slot.
      restart_policy:
        condition: on-failure
        delay: 2s

networks:
  hostnet:
    external: true
    name: host

secrets:
  ca:
    file: ${SHRINKRL_TLS_DIR:?set SHRINKRL_TLS_DIR}/ca.pem
  cert:
    file: ${SHRINKRL_TLS_DIR:?set SHRINKRL_TLS_DIR}/cert.pem
  key:
    file: ${SHRINKRL_TLS_DIR:?set SHRINKRL_TLS_DIR}/key.pem
  token:
    file: ${SHRINKRL_TLS_DIR:?set SHRINKRL_TLS_DIR}/token
