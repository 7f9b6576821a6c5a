# Laid over deploy/stack.yaml on a swarm of several nodes: the actors run
# on worker nodes only, spread over them, so that the manager's cores are
# the learner's and the model server's.
#
#   docker stack deploy --resolve-image never -c deploy/stack.yaml \
#     -c deploy/stack.workers.yaml shrinkrl
#
# docs/deploy.md "Several nodes"; tests/deploy/swarm_nodes_test.sh runs it
# on three nodes.
version: "3.8"

services:
  actor:
    deploy:
      placement:
        constraints: [node.role == worker]
        preferences:
          - spread: node.id
