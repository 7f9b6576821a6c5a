#!/usr/bin/env bash
# Integration test of --metrics-listen with Debian's real Prometheus: a
# model server, a PPO-MBS learner and an actor run on loopback, each with
# --metrics-listen 127.0.0.1:0; a Prometheus server scrapes the three every
# second, and the metrics are read back through its HTTP query API
# (/api/v1/query, /api/v1/metadata). Every wait is bounded; what the test
# started is stopped by pid and its folder removed on every exit.
#
#   tests/deploy/prometheus_test.sh BUILD_DIR
#
# Exit 77 (CTest: skipped) without the prometheus binary, except with
# CI=true (deploy/install-deps.sh test installs it).
set -euo pipefail
build=$(cd "$1" && pwd)
bin=$build/deploy
t0=$SECONDS
say() { echo "prometheus_test [$((SECONDS - t0)) s]: $*"; }
skip() {
  if [ "${CI:-}" = true ]; then say "FAIL (CI=true, so no skip): $*"; exit 1; fi
  say "SKIP: $*"; exit 77
}
command -v prometheus >/dev/null ||
  skip "the prometheus binary is missing (deploy/install-deps.sh test)"
command -v python3 >/dev/null || skip "python3 is missing"

work=$(mktemp -d /tmp/shrinkrl-prometheus.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for _ in $(seq 50); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  [ -n "${KEEP:-}" ] || rm -rf "$work"
}
trap cleanup EXIT
dump() {
  for f in "$work"/*.log; do echo "--- $f (last 20 lines)"; tail -20 "$f"; done
}
fail() { say "FAIL: $*"; dump; exit 1; }

# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
  local limit=$1
  shift
  local until=$((SECONDS + limit))
  until "$@"; do
    [ $SECONDS -lt $until ] || return 1
    sleep 0.2
  done
}
# The port of the "metrics on http://HOST:PORT/metrics" line of log $1.
metrics_port() {
  sed -n 's|.*metrics on http://127\.0\.0\.1:\([0-9]*\)/metrics.*|\1|p' "$1" |
    head -1
}
has_metrics_port() { [ -n "$(metrics_port "$1")" ]; }
has_file() { [ -s "$1" ]; }

cd "$work"
"$bin/shrinkrl-model-server" --env hopper --listen 127.0.0.1:0 \
  --port-file ms.port --state-dir ms --metrics-listen 127.0.0.1:0 \
  > model-server.log 2>&1 &
pids+=($!)
wait_for 60 has_file ms.port || fail "the model server wrote no port"
"$bin/shrinkrl-learner" --env hopper --algo ppo-mbs --steps 100000000 \
  --batch-steps 500 --inner-iters 2 --subbatches 4 --actors 1 \
  --mbs-horizon 10 --eval-every-steps 1000 --eval-steps 200 --name p \
  --listen 127.0.0.1:0 --port-file learner.port \
  --model-server "127.0.0.1:$(cat ms.port)" --metrics-listen 127.0.0.1:0 \
  > learner.log 2>&1 &
pids+=($!)
wait_for 60 has_file learner.port || fail "the learner wrote no port"
# One call the learner's server-side call metrics must count.
"$bin/shrinkrl" health "127.0.0.1:$(cat learner.port)" > /dev/null ||
  fail "the learner is not healthy"
"$bin/shrinkrl-actor" --env hopper --learner "127.0.0.1:$(cat learner.port)" \
  --metrics-listen :0 > actor.log 2>&1 &
pids+=($!)
for role in model-server learner actor; do
  wait_for 60 has_metrics_port "$role.log" ||
    fail "$role logged no metrics address"
done
say "metrics on ports model-server $(metrics_port model-server.log)," \
  "learner $(metrics_port learner.log), actor $(metrics_port actor.log)"

# A free loopback port for Prometheus's own web server.
prom_port=$(python3 -c 'import socket
s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
cat > prometheus.yml <<EOF
global:
  scrape_interval: 1s
  scrape_timeout: 1s
scrape_configs:
  - job_name: shrinkrl-model-server
    static_configs:
      - targets: ['127.0.0.1:$(metrics_port model-server.log)']
  - job_name: shrinkrl-learner
    static_configs:
      - targets: ['127.0.0.1:$(metrics_port learner.log)']
  - job_name: shrinkrl-actor
    static_configs:
      - targets: ['127.0.0.1:$(metrics_port actor.log)']
EOF
prometheus --config.file=prometheus.yml --storage.tsdb.path="$work/tsdb" \
  --web.listen-address="127.0.0.1:$prom_port" > prometheus.log 2>&1 &
pids+=($!)

# GET of Prometheus's API path $1; prints the body.
api() {
  python3 - "http://127.0.0.1:$prom_port$1" <<'EOF'
import sys, urllib.request
with urllib.request.urlopen(sys.argv[1], timeout=5) as r:
    sys.stdout.write(r.read().decode())
EOF
}
ready() { api /-/ready >/dev/null 2>&1; }
wait_for 60 ready || fail "prometheus did not become ready"
say "prometheus ready on 127.0.0.1:$prom_port"

# The value of instant query $1 ("" when it has no sample; the first of
# several).
query() {
  api "/api/v1/query?query=$(python3 -c 'import sys, urllib.parse
print(urllib.parse.quote(sys.argv[1]))' "$1")" | python3 -c 'import json, sys
r = json.load(sys.stdin)["data"]["result"]
print(r[0]["value"][1] if r else "")'
}
# Whether query $1's value satisfies the Python condition $2 on v.
holds() {
  local v
  v=$(query "$1" 2>/dev/null) || return 1
  [ -n "$v" ] && python3 -c "import sys; v = float(sys.argv[1]); sys.exit(0 if ($2) else 1)" "$v"
}
expect() {
  wait_for 120 holds "$1" "$2" ||
    fail "within 120 s, $1 = '$(query "$1" 2>/dev/null || true)', not $2"
  say "ok: $1 = $(query "$1") ($2)"
}

# Every target scraped; then the run's metrics through PromQL.
for job in shrinkrl-model-server shrinkrl-learner shrinkrl-actor; do
  expect "up{job=\"$job\"}" "v == 1"
done
expect 'shrinkrl_build_info{job="shrinkrl-learner",role="learner"}' "v == 1"
expect 'shrinkrl_learner_iteration' "v >= 3"
expect 'shrinkrl_learner_env_steps_total' "v >= 1500"
expect 'shrinkrl_learner_steps_per_second' "v > 0"
expect 'shrinkrl_learner_connected_actors' "v == 1"
expect 'shrinkrl_learner_chunks_accepted_total' "v > 0"
expect 'count(shrinkrl_learner_chunks_stale_total)' "v == 6"
expect 'shrinkrl_learner_grants_revoked_total' "v == 0"
expect 'shrinkrl_learner_chunks_rejected_total{reason="invalid"}' "v == 0"
expect 'shrinkrl_learner_eval_return' "v == v"
expect 'shrinkrl_learner_model_val_loss' "v > 0"
expect 'shrinkrl_learner_imagined_steps_total' "v > 0"
expect 'shrinkrl_learner_model_server_call_seconds_count{method="AddIteration"}' "v >= 3"
expect 'shrinkrl_rpc_server_handled_total{job="shrinkrl-learner",method="/grpc.health.v1.Health/Check",code="OK"}' "v >= 1"
expect 'shrinkrl_rpc_server_handling_seconds_count{job="shrinkrl-model-server",method="/shrinkrl.proto.ModelServer/AddTransitions"}' "v >= 3"
expect 'shrinkrl_model_server_replay_size' "v >= 1500"
expect 'shrinkrl_model_server_has_model' "v == 1"
expect 'shrinkrl_actor_env_steps_total' "v >= 1500"
expect 'shrinkrl_actor_policy_version' "v >= 2"

# HELP and TYPE reached Prometheus as metadata.
metadata=$(api '/api/v1/metadata?metric=shrinkrl_learner_env_steps_total')
case $metadata in
  *'"type":"counter"'*'"help":"Environment steps of the run'*) say "ok: metadata" ;;
  *) fail "metadata of shrinkrl_learner_env_steps_total: $metadata" ;;
esac
say "PASS"
