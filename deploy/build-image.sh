#!/usr/bin/env bash
# Builds the shrinkrl image from source: deploy/Dockerfile, target runtime
# (a Debian 12 build stage, then the slim runtime image). Uses docker, or
# podman where there is no docker (CONTAINER_TOOL overrides). Extra
# arguments go to the build command (e.g. --network host, --pull=never).
#
#   deploy/build-image.sh [TAG] [build args...]    (TAG: localhost/shrinkrl:latest)
set -euo pipefail
cd "$(dirname "$0")/.."
tag=${1:-localhost/shrinkrl:latest}
shift || true
tool=${CONTAINER_TOOL:-$(command -v docker || command -v podman || true)}
[ -n "$tool" ] || { echo "build-image: needs docker or podman" >&2; exit 1; }
"$tool" build -f deploy/Dockerfile --target runtime -t "$tag" "$@" .
echo "built $tag; try: $tool run --rm $tag shrinkrl envs"
