# The three processes of shrinkrl as a Compose application (Compose
# specification; Docker Compose, or podman-compose on a machine without
# Docker). Every service uses the host's network and binds 127.0.0.1 unless
# SHRINKRL_LISTEN_HOST says otherwise, so nothing leaves the machine by
# default. Debian 12's podman-compose 1.0.3 adds a bridge network to
# host-networked services, which podman refuses: use deploy/podman-compose,
# the same tool with that one fix. Configure with environment variables:
#
#   SHRINKRL_IMAGE     image to run (default localhost/shrinkrl:latest)
#   SHRINKRL_RUNS      host folder mounted as /runs (default ./runs)
#   SHRINKRL_ENV / SHRINKRL_ALGO / SHRINKRL_STEPS / SHRINKRL_SEED / SHRINKRL_NAME
#   SHRINKRL_TASK_FLAGS  `--task=/runs/PATH` for a task file of your own
#                      under the runs folder (SHRINKRL_ENV then its id)
#   SHRINKRL_ACTORS    actor replicas, and actors the learner waits for (2)
#   SHRINKRL_LEARNER_FLAGS  more `shrinkrl train` flags for the learner
#   LEARNER_PORT / MODEL_SERVER_PORT (50051 / 50052)
#   SHRINKRL_LEARNER_HOST / SHRINKRL_MODEL_SERVER_HOST  where clients find
#                      the servers (127.0.0.1; another host's address when
#                      actors run elsewhere, see docs/deploy.md)
#   SHRINKRL_TLS_FLAGS / SHRINKRL_SERVER_TLS_FLAGS / SHRINKRL_CLIENT_TLS_FLAGS
#                      TLS and token flags for every process / the servers /
#                      the clients (health checks included), with the files
#                      under /runs: `shrinkrl credentials RUNS/tls` prints
#                      them for one machine; docs/deploy.md has the recipe
#                      for several. Unset: plaintext, no token.
#
#   docker compose -f deploy/compose.yaml up -d [--scale actor=N]
#   SHRINKRL_ACTORS=3 deploy/podman-compose -f deploy/compose.yaml up -d
#
# podman-compose 1.0 ignores `--scale` and depends_on health conditions:
# scale by SHRINKRL_ACTORS (read into deploy.replicas) and rely on every
# process waiting for and retrying its peers itself, which they do.
#
# No top-level `name:` (Debian 12's docker-compose 1.29 rejects it): the
# project is named by `-p` or COMPOSE_PROJECT_NAME, else after this folder.
# Every variable has a default, so `docker-compose config -q` passes bare
# (the flag variables' is one space: podman-compose 1.0 leaves an empty
# default `${VAR:-}` in the command unexpanded).

x-common: &common
  image: ${SHRINKRL_IMAGE:-localhost/shrinkrl:latest}
  network_mode: host
  volumes:
    - ${SHRINKRL_RUNS:-./runs}:/runs

services:
  model-server:
    <<: *common
    command: >-
      shrinkrl-model-server --env=${SHRINKRL_ENV:-hopper} ${SHRINKRL_TASK_FLAGS:- }
      --listen=${SHRINKRL_LISTEN_HOST:-127.0.0.1}:${MODEL_SERVER_PORT:-50052}
      --state-dir=/runs/${SHRINKRL_NAME:-compose}-model-server
      --seed=${SHRINKRL_SEED:-0}
      ${SHRINKRL_TLS_FLAGS:- } ${SHRINKRL_SERVER_TLS_FLAGS:- }
    healthcheck:
      test: ["CMD-SHELL", "shrinkrl health ${SHRINKRL_LISTEN_HOST:-127.0.0.1}:${MODEL_SERVER_PORT:-50052} ${SHRINKRL_TLS_FLAGS:- } ${SHRINKRL_CLIENT_TLS_FLAGS:- }"]
      interval: 5s
      timeout: 5s
      retries: 12
    restart: unless-stopped

  learner:
    <<: *common
    # The learner writes /runs/<name>. A learner that dies is started again
    # and continues from its newest checkpoint (--resume-if-exists); one
    # that finished exits 0 and stays down (started again by hand, it
    # refuses the finished run, exit 2, at most 3 times).
    command: >-
      shrinkrl-learner --resume-if-exists --env=${SHRINKRL_ENV:-hopper} ${SHRINKRL_TASK_FLAGS:- }
      --algo=${SHRINKRL_ALGO:-ppo-mbs} --steps=${SHRINKRL_STEPS:-100000}
      --seed=${SHRINKRL_SEED:-0} --actors=${SHRINKRL_ACTORS:-2}
      --out=/runs --name=${SHRINKRL_NAME:-compose}
      --listen=${SHRINKRL_LISTEN_HOST:-127.0.0.1}:${LEARNER_PORT:-50051}
      --model-server=${SHRINKRL_MODEL_SERVER_HOST:-127.0.0.1}:${MODEL_SERVER_PORT:-50052}
      ${SHRINKRL_TLS_FLAGS:- } ${SHRINKRL_SERVER_TLS_FLAGS:- }
      ${SHRINKRL_CLIENT_TLS_FLAGS:- } ${SHRINKRL_LEARNER_FLAGS:- }
    depends_on:
      model-server:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "shrinkrl health ${SHRINKRL_LISTEN_HOST:-127.0.0.1}:${LEARNER_PORT:-50051} ${SHRINKRL_TLS_FLAGS:- } ${SHRINKRL_CLIENT_TLS_FLAGS:- }"]
      interval: 5s
      timeout: 5s
      retries: 12
    restart: on-failure:3

  actor:
    <<: *common
    command: >-
      shrinkrl-actor --env=${SHRINKRL_ENV:-hopper} ${SHRINKRL_TASK_FLAGS:- }
      --learner=${SHRINKRL_LEARNER_HOST:-127.0.0.1}:${LEARNER_PORT:-50051}
      --seed=${SHRINKRL_SEED:-0}
      ${SHRINKRL_TLS_FLAGS:- } ${SHRINKRL_CLIENT_TLS_FLAGS:- }
    depends_on:
      learner:
        condition: service_healthy
    deploy:
      replicas: ${SHRINKRL_ACTORS:-2}
    # An actor exits 0 when the run is over; anything else restarts it.
    restart: on-failure

