# shellcheck shell=bash
# Sourced by the deploy tests that run the container image
# (compose_test.sh, swarm_test.sh): podman as it works on these machines,
# and the runtime image built with it from the binaries of a build tree.
#
#   . tests/deploy/containers_lib.sh
#   podman_conf WORK                # WORK/containers.conf, exported as CONTAINERS_CONF
#   runtime_image SRC BUILD WORK TAG [podman build args...]
#   read -r a b < <(free_ports 2)  # free TCP ports on 127.0.0.1
#
# runtime_image makes the Debian 12 base image the Dockerfile names from a
# debootstrap tarball cached in $SHRINKRL_CACHE (default /var/cache/shrinkrl;
# no registry is reachable here), stages BUILD's binaries with `cmake
# --install` and builds TAG from them (Dockerfile target runtime-prebuilt).
# The caller defines say(); a failed step prints its log's tail and exits.

# What works on these machines: runc (crun fails on their cgroups),
# cgroupfs, and no default ulimits.
podman_conf() {
  cat > "$1/containers.conf" <<'CONF'
[containers]
default_ulimits = []
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
CONF
  export CONTAINERS_CONF=$1/containers.conf
}

runtime_image() {
  local src=$1 build=$2 work=$3 tag=$4
  shift 4
  local base=docker.io/library/debian:bookworm-slim
  local cache=${SHRINKRL_CACHE:-/var/cache/shrinkrl}
  local tarball=$cache/debian-bookworm-minbase.tar
  if ! podman image exists "$base"; then
    if [ ! -f "$tarball" ]; then
      say "debootstrap of Debian 12 (cached in $tarball afterwards)"
      mkdir -p "$cache"
      debootstrap --variant=minbase bookworm "$work/rootfs" http://deb.debian.org/debian \
        > "$work/debootstrap.log" 2>&1 || { tail -20 "$work/debootstrap.log"; exit 1; }
      tar -C "$work/rootfs" -cf "$tarball.tmp" . && mv "$tarball.tmp" "$tarball"
      rm -rf "$work/rootfs"
    fi
    podman import "$tarball" "$base" >/dev/null
  fi
  say "base image ready"
  cmake --install "$build" --prefix "$work/ctx/stage" >/dev/null
  podman build --pull=never --network host --target runtime-prebuilt "$@" \
    -t "$tag" -f "$src/deploy/Dockerfile" "$work/ctx" > "$work/build.log" 2>&1 ||
    { tail -30 "$work/build.log"; exit 1; }
  say "runtime image $tag built"
}

# free_ports N: N TCP ports free on 127.0.0.1 now, on one line.
free_ports() {
  /usr/bin/python3 -c '
import socket, sys
s = [socket.socket() for _ in range(int(sys.argv[1]))]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])' "$1"
}
