# shellcheck shell=bash
# Sourced by the Swarm tests (swarm_test.sh, swarm_nodes_test.sh): Docker
# engines of the test's own, each with all of its state in a folder of its
# own, and their removal without leftovers.
#
#   . tests/deploy/engine_lib.sh
#   engine_require                    # skip unless docker.io, podman, debootstrap, root
#   engine_init WORK                  # before starting an engine
#   engine_start NAME [NETNS]         # a dockerd in WORK/NAME (in NETNS, own host name)
#   dk NAME ARGS...                   # the docker client on NAME's socket
#   engine_stop NAME                  # SIGTERM, SIGKILL after 40 s, reaped
#   engine_cleanup                    # on exit: every engine, whatever state it is in
#
# An engine makes no iptables rules and no docker0 bridge, stores images
# and containers with overlay2, and runs its own containerd; its config file is
# its own (not the host's /etc/docker/daemon.json). In a network namespace
# it is started with `nsenter --net` only: `ip netns exec` remounts /sys,
# and Debian's dockerd then stops with "Devices cgroup isn't mounted". It
# also gets a UTS namespace with the host name NAME, so that `docker node
# ls` tells the nodes apart. The caller has sourced tests/deploy/test_lib.sh.

# Debian's docker.io by the paths `dpkg -L docker.io` gives: another
# `docker` may come first on PATH.
dockerd_bin=/usr/sbin/dockerd docker_bin=/usr/bin/docker
declare -A engine_pid=()

# What an engine and the runtime image need here; skip (test_lib.sh) if
# any is missing.
engine_require() {
  { [ -x "$dockerd_bin" ] && [ -x "$docker_bin" ]; } ||
    skip "Debian's docker.io is missing (deploy/install-deps.sh deploy)"
  command -v podman >/dev/null || skip "podman is missing (deploy/install-deps.sh deploy)"
  command -v debootstrap >/dev/null || skip "debootstrap is missing"
  [ "$(id -u)" -eq 0 ] || skip "needs root (docker daemons of its own)"
}

engine_init() {
  engine_work=$1
  # What dockerd makes outside its folders, removed afterwards where no
  # engine had made it before: /run/docker/plugins and the cgroupfs parent
  # "docker"; the swarm's gateway bridge in the root namespace.
  engine_had_gwbridge=$(if ip link show docker_gwbridge >/dev/null 2>&1; then echo y; fi)
  engine_had_run_docker=$(if [ -e /run/docker ]; then echo y; fi)
  engine_had_cgroup=$(for d in /sys/fs/cgroup/*/docker; do if [ -d "$d" ]; then echo y; break; fi; done)
}

dk() { local n=$1; shift; "$docker_bin" -H "unix://$engine_work/$n/docker.sock" "$@"; }
alive() { local s; s=$(cut -d' ' -f3 "/proc/$1/stat" 2>/dev/null) && [ "$s" != Z ]; }

engine_start() {
  local name=$1 ns=${2:-} dir=$engine_work/$1
  mkdir -p "$dir"
  printf '{"deprecated-key-path": "%s"}\n' "$dir/key.json" > "$dir/daemon.json"
  local in=()
  # nsenter and unshare exec (no fork), so $! is dockerd's pid.
  if [ -n "$ns" ]; then
    # shellcheck disable=SC2016 # $0 and $@ are sh's
    in=(nsenter "--net=/run/netns/$ns" unshare --uts sh -c 'hostname "$0" && exec "$@"' "$name")
  fi
  "${in[@]}" "$dockerd_bin" --config-file "$dir/daemon.json" \
    --data-root "$dir/data" --exec-root "$dir/exec" \
    --pidfile "$dir/dockerd.pid" -H "unix://$dir/docker.sock" \
    --iptables=false --ip6tables=false --bridge=none --storage-driver=overlay2 \
    > "$dir/dockerd.log" 2>&1 &
  engine_pid[$name]=$!
  local until=$((SECONDS + 60))
  until dk "$name" version >/dev/null 2>&1; do
    alive "${engine_pid[$name]}" || fail "dockerd $name exited: $(tail -3 "$dir/dockerd.log")"
    [ $SECONDS -lt $until ] || fail "no answer from dockerd $name on $dir/docker.sock within 60 s"
    sleep 0.5
  done
  [ "$(cat "$dir/dockerd.pid")" = "${engine_pid[$name]}" ] ||
    fail "dockerd $name's pid file says $(cat "$dir/dockerd.pid"), not ${engine_pid[$name]}"
  say "dockerd $name running, pid ${engine_pid[$name]}${ns:+, in network namespace $ns}"
}

engine_stop() {
  local name=$1 pid=${engine_pid[$1]:-}
  [ -n "$pid" ] || return 0
  kill -TERM "$pid" 2>/dev/null || true
  local until=$((SECONDS + 40))
  while alive "$pid" && [ $SECONDS -lt $until ]; do sleep 0.2; done
  if alive "$pid"; then
    say "dockerd $name ($pid) still running 40 s after SIGTERM: SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
  fi
  wait "$pid" 2>/dev/null || true
  say "dockerd $name stopped"
  engine_pid[$name]=
}

# The processes whose command lines name WORK (containerd, shims, clients),
# and the mounts under it.
engine_processes() { pgrep -f -- "$engine_work/" || true; }
engine_mounts() { awk '{print $5}' /proc/self/mountinfo | grep -E "^$engine_work(/|$)" | sort -r || true; }

# The containers' processes of every engine (in their cgroups, named by
# container id).
engine_kill_containers() {
  local c p
  for c in "$engine_work"/*/data/containers/*/; do
    [ -d "$c" ] || continue
    c=$(basename "$c")
    for p in /sys/fs/cgroup/*/docker/"$c"; do
      [ -d "$p" ] || continue
      xargs -r kill -KILL < "$p/cgroup.procs" 2>/dev/null
      rmdir "$p" 2>/dev/null
    done
  done
}

# Leave whatever swarm, stop, then remove what a daemon that did not stop
# cleanly leaves behind.
engine_cleanup() {
  set +e
  local n p
  for n in "${!engine_pid[@]}"; do
    p=${engine_pid[$n]}
    if [ -z "$p" ] || ! alive "$p"; then continue; fi
    timeout 30 "$docker_bin" -H "unix://$engine_work/$n/docker.sock" swarm leave --force >/dev/null 2>&1
  done
  for n in "${!engine_pid[@]}"; do engine_stop "$n"; done
  for p in $(engine_processes); do kill -KILL "$p" 2>/dev/null; done
  engine_kill_containers
  for p in $(engine_mounts); do umount "$p" 2>/dev/null || umount -l "$p"; done
  [ -n "$engine_had_cgroup" ] || rmdir /sys/fs/cgroup/*/docker 2>/dev/null
  [ -n "$engine_had_gwbridge" ] || ip link delete docker_gwbridge 2>/dev/null
  [ -n "$engine_had_run_docker" ] || { rmdir /run/docker/plugins && rmdir /run/docker; } 2>/dev/null
  return 0
}

# After every engine stopped cleanly: fail if a process or a mount of
# theirs is left. dockerd 20.10 leaves its default network namespace's
# file mounted; that one is unmounted here.
engine_check_gone() {
  local left n
  left=$(engine_processes)
  [ -z "$left" ] || fail "processes left after the daemons stopped: $(ps -o pid=,args= -p "$(echo "$left" | paste -sd,)")"
  for n in "${!engine_pid[@]}"; do
    if engine_mounts | grep -x "$engine_work/$n/exec/netns/default" > /dev/null; then
      umount "$engine_work/$n/exec/netns/default"
    fi
  done
  left=$(engine_mounts)
  [ -z "$left" ] || fail "mounts left after the daemons stopped: $left"
}
