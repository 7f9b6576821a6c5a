#!/usr/bin/env bash
# Installs the Debian 12 packages shrinkrl needs, by group. Idempotent; run as
# root (or with sudo available) on a fresh machine.
#
#   deploy/install-deps.sh [build] [test] [deploy] [bench] [all]
#
# With no group it installs `build`. docs/design.md §7 lists what each group is for.
set -euo pipefail

declare -A GROUPS_PKGS=(
  [build]="build-essential cmake python3-dev pybind11-dev libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto libeigen3-dev libabsl-dev libmujoco-dev libmujoco-samples libqhull-dev libgl-dev libopengl-dev libegl-dev libegl-mesa0 libgl1-mesa-dri ffmpeg libcli11-dev libssl-dev libgtest-dev libgmock-dev libbenchmark-dev python3-matplotlib libopenblas-dev"
  [test]="clang libclang-rt-14-dev clang-format openssl iproute2 python3 python3-yaml python3-pytest python3-pandas prometheus"
  [deploy]="podman podman-compose runc debootstrap docker-compose docker.io"
  [bench]="linux-perf valgrind python3-torch libopenblas0-pthread time"
)

usage() {
  echo "usage: $0 [build] [test] [deploy] [bench] [all]" >&2
  exit 2
}

groups=("$@")
[ ${#groups[@]} -gt 0 ] || groups=(build)
pkgs=()
for g in "${groups[@]}"; do
  case "$g" in
    all) for k in build test deploy bench; do pkgs+=(${GROUPS_PKGS[$k]}); done ;;
    build|test|deploy|bench) pkgs+=(${GROUPS_PKGS[$g]}) ;;
    -h|--help) usage ;;
    *) echo "install-deps: unknown group '$g' (expected build, test, deploy, bench or all)" >&2; exit 2 ;;
  esac
done

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: run as root or install sudo" >&2; exit 1; }
  SUDO=sudo
fi

# Skip apt entirely when everything is already there (fast re-runs).
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages of (${groups[*]}) already installed"
  exit 0
fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
