#!/usr/bin/env bash
# Runs docker/ for real, with podman, as root: builds the base image (docker/build-base.sh)
# and docker/Dockerfile, then deploys three ways and compares each with the same deployment
# on the host (success, result.json, trajectory.csv byte for byte):
#   (a) scripts/deploy.sh --robots 2 --record in one container with only loopback; its bag,
#       on a mounted volume, must open on the host (colcos-bag info);
#   (b) the arena and two robots as separate containers in one pod with only loopback;
#   (c) docker/compose.yaml as it is (arena and six robots) inside a network namespace with
#       no uplink (the compose network exists only in there).
# Every ROS process runs where only loopback leads anywhere; (a), (b) and the host runs use
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, (c) the compose file's SUBNET on its own bridge.
# Only the builds use the network (--network=host: apt and pip; no NAT rule is made).
# podman's storage, run-time state and configuration live in one folder of their own,
# removed at the end unless --keep. Exit status 77: podman cannot run on this machine.
set -euo pipefail

usage() {
    cat <<'USAGE'
usage: docker/check.sh [options]   (as root)

options:
  --dir DIR    podman's folder (storage, configuration, logs, run directories);
               default: a new /var/tmp/colcos-podman.XXXXXX
  --keep       keep that folder (images included) instead of removing it at the end
  --no-build   reuse the images in --dir DIR (from a run with --keep)
  -h, --help   show this help and exit

exit status: 0 all checks passed, 1 a check failed, 2 bad usage,
             77 podman cannot run here (not root, no apt-get, no network namespaces, ...)
USAGE
}

dir="" keep=false build=true
need() { [ $# -ge 2 ] || { echo "check.sh: $1 needs a value" >&2; exit 2; }; }
while [ $# -gt 0 ]; do
    case "$1" in
        --dir) need "$@"; dir="$2"; shift 2 ;;
        --keep) keep=true; shift ;;
        --no-build) build=false; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "check.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    esac
done
if ! $build && [ -z "$dir" ]; then
    echo "check.sh: --no-build needs --dir DIR (a folder kept by an earlier --keep)" >&2; exit 2
fi

root="$(cd "$(dirname "$0")/.." && pwd)"
started=$SECONDS
say() { printf 'check [%3ds] %s\n' $((SECONDS - started)) "$*"; }
fail() { echo "check.sh: FAILED: $*" >&2; exit 1; }
cannot() {
    echo "check.sh: podman cannot run here: $*" >&2
    echo "check.sh: (needs root on Debian with apt-get or the packages installed," \
         "network namespaces, overlayfs and cgroups)" >&2
    exit 77
}

image=localhost/colcos:check
project=colcos                    # podman-compose names its images PROJECT_SERVICE
seed=1                            # of (a) and (b); (c) has compose.yaml's

# --- what podman needs ----------------------------------------------------------------
[ "$(id -u)" = 0 ] || cannot "check.sh runs as root (podman rootful, network namespaces)"
unshare -n true 2>/dev/null || cannot "'unshare -n' fails (no network namespaces)"
[ -x "$root/.venv/bin/colcos-arena" ] ||
    fail "the host runs need the project's venv ($root/.venv): run ./test.sh once"
py="$root/.venv/bin/python"
# compose.yaml's services, and its arena's robots, seed and timing (colcos-arena --check).
read -r -a services < <("$py" -c 'import sys, yaml
print(*yaml.safe_load(open(sys.argv[1]))["services"])' "$root/docker/compose.yaml")
mapfile -t arena_command < <("$py" -c 'import sys, yaml
print(*yaml.safe_load(open(sys.argv[1]))["services"]["arena"]["command"], sep="\n")' \
    "$root/docker/compose.yaml")
compose_facts="$("$root/.venv/bin/colcos-arena" "${arena_command[@]:1}" --check)" ||
    fail "colcos-arena refuses compose.yaml's arena arguments: ${arena_command[*]:1}"
fact() { awk -v k="$1" '$1 == k {print $2}' <<<"$compose_facts"; }
# The host run each container deployment is compared with: deploy.sh's options.
declare -A host_args=([a]="--robots 2 --seed $seed --record" [b]="--robots 2 --seed $seed"
                      [c]="--robots $(fact robots) --seed $(fact seed) --timing $(fact timing)")
packages=(podman runc catatonit netavark aardvark-dns iptables mmdebstrap podman-compose)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q '^install ok installed$' ||
        missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    command -v apt-get >/dev/null || cannot "no apt-get to install ${missing[*]}"
    say "installing ${missing[*]} (apt-get)"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        --no-install-recommends "${missing[@]}"; } > /tmp/colcos-check-apt.log 2>&1 || {
        tail -n 20 /tmp/colcos-check-apt.log >&2
        cannot "apt-get install ${missing[*]} failed (above: the end of /tmp/colcos-check-apt.log)"
    }
    rm -f /tmp/colcos-check-apt.log
fi

# --- the host before ------------------------------------------------------------------
# Paths podman or netavark write by default whatever the configuration says.
default_paths=(/var/lib/containers /run/containers /run/libpod /etc/containers/networks
               /etc/cni/net.d /var/lib/cni /run/netns)
host_state() {
    echo "## iptables"; iptables-save 2>/dev/null | grep -v '^#' | sed 's/ \[[0-9]*:[0-9]*\]$//'
    echo "## ip6tables"; ip6tables-save 2>/dev/null | grep -v '^#' | sed 's/ \[[0-9]*:[0-9]*\]$//'
    echo "## nft"; nft list ruleset 2>/dev/null | sed 's/counter packets [0-9]* bytes [0-9]*/counter/'
    echo "## links"; ip -o link show | awk -F': ' '{print $2}' | grep -E '^(podman|veth|cni|br-)' || true
    echo "## mounts"; findmnt -rn -o TARGET | grep -E 'containers|libpod|netns|colcos-podman' || true
    echo "## processes"; ps -eo comm= | grep -xE 'conmon|aardvark-dns|netavark|catatonit' | sort | uniq -c || true
    echo "## paths"
    local p
    for p in "${default_paths[@]}"; do
        if [ -e "$p" ]; then find "$p" | sort; else echo "absent $p"; fi
    done
}
state_before="$(host_state)"

# --- podman's own folder --------------------------------------------------------------
# A folder given with --dir is new, or one this script made (it is removed at the end).
if [ -z "$dir" ]; then
    dir="$(mktemp -d /var/tmp/colcos-podman.XXXXXX)"
elif [ -e "$dir" ] && [ ! -e "$dir/.colcos-check" ] && [ -n "$(ls -A "$dir" 2>/dev/null)" ]; then
    echo "check.sh: --dir $dir: not empty and not made by docker/check.sh (no .colcos-check)" >&2
    exit 2
else
    mkdir -p "$dir"
    dir="$(cd "$dir" && pwd)"
fi
touch "$dir/.colcos-check"
# Run directories and logs start empty (a kept folder holds the last run's).
rm -rf "$dir"/{logs,runs,host,compose}
mkdir -p "$dir"/{storage,run,networks,logs,runs}
# podman lowers its own RLIMIT_NPROC to 32768 and RLIMIT_NOFILE to at most 1048576 when it
# starts; a container's limits may not exceed podman's, nor the host's hard limits.
nofile="$(ulimit -Hn)"; [ "$nofile" = unlimited ] || [ "$nofile" -gt 1048576 ] && nofile=1048576
nproc="$(ulimit -Hu)"; [ "$nproc" = unlimited ] || [ "$nproc" -gt 32768 ] && nproc=32768
cat > "$dir/storage.conf" <<EOF
[storage]
driver = "overlay"
graphroot = "$dir/storage"
runroot = "$dir/run/storage"
EOF
# runc: crun refuses a cgroup v1/v2 hybrid layout. cgroupfs and file events: no systemd.
cat > "$dir/containers.conf" <<EOF
[containers]
default_ulimits = ["nofile=$nofile:$nofile", "nproc=$nproc:$nproc"]
log_driver = "k8s-file"
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
events_logfile_path = "$dir/run/events.log"
tmp_dir = "$dir/run/libpod"
[network]
network_backend = "netavark"
network_config_dir = "$dir/networks"
EOF
# Nothing is ever pulled: every image is built here.
cat > "$dir/registries.conf" <<EOF
unqualified-search-registries = []
short-name-mode = "disabled"
EOF
export CONTAINERS_CONF="$dir/containers.conf" CONTAINERS_STORAGE_CONF="$dir/storage.conf"
export CONTAINERS_REGISTRIES_CONF="$dir/registries.conf"

build_job="" host_jobs=""         # background jobs: the image build, the host runs
holder=""                         # the process that holds (c)'s network namespace
in_netns() { nsenter --net="/proc/$holder/ns/net" -- "$@"; }
# Removes every container, pod and network in the folder, the namespace, and what podman
# made in its default paths during the check; then compares the host with before.
cleanup() {
    local rc=$? p m added
    trap - EXIT INT TERM
    set +e
    # The host runs' subshell, and the deploy.sh it waits for (which stops its own children).
    if [ -n "$host_jobs" ]; then
        pkill -TERM -P "$host_jobs"; kill "$host_jobs" 2>/dev/null; wait "$host_jobs" 2>/dev/null
    fi
    if [ -n "$build_job" ]; then kill "$build_job" 2>/dev/null; wait "$build_job" 2>/dev/null; fi
    if [ -d "$dir/storage" ]; then
        say "cleaning up"
        if [ -n "$holder" ]; then
            in_netns podman pod rm -a -f -t 0 >/dev/null 2>&1
            in_netns podman rm -a -f -t 0 >/dev/null 2>&1
        fi
        podman pod rm -a -f -t 0 >/dev/null 2>&1
        podman rm -a -f -t 0 >/dev/null 2>&1
        podman network prune -f >/dev/null 2>&1
        $keep && podman system prune -f >/dev/null 2>&1  # build leftovers; images stay
    fi
    # conmon outlives its container by a moment.
    for t in $(seq 1 100); do pgrep -f "conmon .*$dir/storage" >/dev/null || break; sleep 0.1; done
    if [ -n "$holder" ]; then kill "$holder" 2>/dev/null; wait "$holder" 2>/dev/null; fi
    # What the check added there (netavark's and aardvark-dns's run-time state, the image
    # layers' info cache, netns mount points): all of it, or only the new entries.
    for p in "${default_paths[@]}"; do
        [ -e "$p" ] || continue
        if grep -qxF "absent $p" <<<"$state_before"; then
            added="$p"
        else
            added="$(comm -13 <(grep "^$p" <<<"$state_before") <(find "$p" | sort) | sort -r)"
        fi
        for m in $added; do
            findmnt -rn -o TARGET | grep "^$m" | sort -r | xargs -r -n 1 umount
            rm -rf "$m"
        done
    done
    for m in $(findmnt -rn -o TARGET | grep "^$dir" | sort -r); do umount "$m"; done
    if $keep; then
        say "kept $dir (podman: CONTAINERS_CONF=$dir/containers.conf" \
            "CONTAINERS_STORAGE_CONF=$dir/storage.conf CONTAINERS_REGISTRIES_CONF=$dir/registries.conf)"
    else
        rm -rf "$dir"
    fi
    local state_after
    state_after="$(host_state)"
    if [ "$state_after" != "$state_before" ]; then
        echo "check.sh: FAILED: the host differs from before the check" \
             "(firewall, links, mounts, processes or podman's default paths):" >&2
        diff <(echo "$state_before") <(echo "$state_after") >&2
        rc=1
    elif [ "$rc" = 0 ]; then
        say "the host is as before: no container, pod, network, firewall rule, mount or process left"
    fi
    [ "$rc" = 0 ] && say "all checks passed"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

say "podman's folder: $dir"
podman run --rm --network=none --rootfs /:O true > "$dir/logs/probe.log" 2>&1 || {
    cat "$dir/logs/probe.log" >&2
    echo "check.sh: podman cannot run here: 'podman run --rootfs /:O true' fails (above)" >&2
    exit 77
}

# --- the host runs (in the background while the images build) -------------------------
# Each in its own loopback-only network namespace with a private /dev/shm, as ./test.sh.
host_run() {
    local name="$1"; shift
    unshare -n -m -- bash -c 'mount -t tmpfs -o mode=1777 tmpfs /dev/shm && ip link set lo up &&
        ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST exec "$0" "$@"' \
        "$root/scripts/deploy.sh" "$@" --no-plot --out "$dir/host/$name" \
        > "$dir/logs/host-$name.log" 2>&1
}
(
    for name in a b c; do
        # shellcheck disable=SC2086
        host_run "$name" ${host_args[$name]} || { echo "$name" > "$dir/logs/host.failed"; exit 1; }
    done
) &
host_jobs=$!

# --- images ---------------------------------------------------------------------------
if $build; then
    say "base image from Debian packages (docker/build-base.sh)"
    "$root/docker/build-base.sh" 2>&1 | sed 's/^/  /'
    say "image $image from docker/Dockerfile (log: $dir/logs/build.log)"
    # The host's CA bundle: TLS from the build container is verified against it.
    podman build --network=host --pull=never \
        -v /etc/ssl/certs/ca-certificates.crt:/etc/ssl/certs/ca-certificates.crt:ro \
        --ignorefile "$root/docker/Dockerfile.dockerignore" \
        -f "$root/docker/Dockerfile" -t "$image" "$root" > "$dir/logs/build.log" 2>&1 &
    build_job=$!
    # The build's steps as progress; tail ends once the build has been waited for.
    tail -n +1 -F --pid="$build_job" "$dir/logs/build.log" 2>/dev/null |
        grep --line-buffered '^STEP' | sed -u 's/^/  /' &
    build_rc=0; wait "$build_job" || build_rc=$?
    build_job=""
    wait $! || true
    [ "$build_rc" = 0 ] ||
        { tail -n 30 "$dir/logs/build.log" >&2; fail "podman build (above: the end of its log)"; }
    # A failed pip install in setup.sh is caught here, not only by the build's status.
    podman run --rm --network=none "$image" colcos-arena --help > /dev/null 2>&1 ||
        fail "the image has no working colcos-arena (see $dir/logs/build.log)"
    for service in "${services[@]}"; do podman tag "$image" "localhost/${project}_$service"; done
fi
podman image exists "$image" || fail "no image $image in $dir (build it: leave out --no-build)"
say "image $image: $(( $(podman image inspect --format '{{.Size}}' "$image") / 1000000 )) MB"

say "host runs (a: ${host_args[a]}; b: ${host_args[b]}; c: ${host_args[c]})"
if ! wait "$host_jobs"; then
    failed="$(cat "$dir/logs/host.failed")"
    tail -n 20 "$dir/logs/host-$failed.log" >&2
    fail "the host run ($failed: deploy.sh ${host_args[$failed]}) failed (above: the end of its log)"
fi
host_jobs=""

# --- comparisons ----------------------------------------------------------------------
# success true, trajectory.csv byte for byte, result.json equal but for what timing decides:
# wall time, and counts of messages that came late, again or out of step.
compare() {
    local name="$1" run="$2" host="$dir/host/$1"
    [ -f "$run/result.json" ] || fail "($name) no result.json in $run"
    python3 - "$run/result.json" "$host/result.json" "$name" <<'PY' || exit 1
import json, sys
run, host = (json.load(open(path)) for path in sys.argv[1:3])
name = sys.argv[3]
measured = {"wall_time_s", "real_time_factor", "late_commands", "resent_readings",
            "rejected_messages"}
if run["success"] is not True:
    sys.exit(f"check.sh: FAILED: ({name}) the trial failed: {run['failure']!r} ({run['reason']})")
diff = sorted(k for k in run.keys() | host.keys() if k not in measured and run.get(k) != host.get(k))
if diff:
    sys.exit(f"check.sh: FAILED: ({name}) result.json differs from the host's in {diff}")
PY
    cmp -s "$run/trajectory.csv" "$host/trajectory.csv" ||
        fail "($name) trajectory.csv differs from the host's ($run, $host)"
    say "($name) success in $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["finishing_time_s"])' \
        "$run/result.json") s sim time; result.json and trajectory.csv ($(wc -l < "$run/trajectory.csv") lines) as on the host"
}
logs_of() {  # the container's output, kept in the run directory
    mkdir -p "$2"
    podman logs "$1" > "$2/container-$1.log" 2>&1 || true
}
wait_for() {  # wait_for SECONDS CONTAINER: its exit status, 124 past the time
    local deadline=$((SECONDS + $1)) state
    while :; do
        state="$(podman inspect --format '{{.State.Status}} {{.State.ExitCode}}' "$2")" || return 125
        [ "${state% *}" = exited ] && return "${state#* }"
        [ $SECONDS -ge $deadline ] && return 124
        sleep 1
    done
}

# --- (a) deploy.sh in one container, recording --------------------------------------
say "(a) scripts/deploy.sh ${host_args[a]} in one container, loopback only"
mkdir -p "$dir/runs/a"
rc=0
# shellcheck disable=SC2086
timeout 300 podman run --rm --name colcos-check-a --network=none \
    -e ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST -v "$dir/runs:/runs" "$image" \
    scripts/deploy.sh ${host_args[a]} --no-plot --out /runs/a \
    > "$dir/runs/a-container.log" 2>&1 || rc=$?
[ "$rc" = 0 ] || { tail -n 20 "$dir/runs/a-container.log" >&2; fail "(a) exit status $rc (above)"; }
compare a "$dir/runs/a"
"$root/.venv/bin/colcos-bag" info "$dir/runs/a/bag" > "$dir/logs/bag-info.txt" 2>&1 ||
    { cat "$dir/logs/bag-info.txt" >&2; fail "(a) the bag does not open on the host"; }
# Lockstep: each robot's wheel_cmd once per step, as many as its trajectory.csv rows.
for i in 1 2; do
    steps="$(grep -c ",robot_$i," "$dir/runs/a/trajectory.csv")"
    count="$(awk -v t="/robot_$i/wheel_cmd" '$2 == t {for (f = 1; f < NF; f++) if ($f == "Count:") print $(f + 1)}' \
        "$dir/logs/bag-info.txt")"
    [ "$count" = "$steps" ] ||
        fail "(a) the bag holds ${count:-no} /robot_$i/wheel_cmd messages, the trajectory $steps steps"
done
say "(a) the bag opens on the host: $(grep -E '^Messages:' "$dir/logs/bag-info.txt" | tr -s ' '), one wheel_cmd per step"

# --- (b) arena and robots in one pod --------------------------------------------------
say "(b) arena and 2 robots, one container each, in one pod, loopback only"
podman pod create --name colcos-check-b --network=none > /dev/null
common=(--pod colcos-check-b -e ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
podman run -d --name colcos-check-b-arena "${common[@]}" -v "$dir/runs:/runs" "$image" \
    scripts/arena.sh --out /runs/b --set robots.count=2 --set "trial.seed=$seed" > /dev/null
for i in 1 2; do
    podman run -d --name "colcos-check-b-robot_$i" "${common[@]}" "$image" scripts/robot.sh "$i" "$seed" > /dev/null
done
rc=0; wait_for 300 colcos-check-b-arena || rc=$?
for c in arena robot_1 robot_2; do logs_of "colcos-check-b-$c" "$dir/runs/b/logs"; done
podman pod rm -f -t 2 colcos-check-b > /dev/null
[ "$rc" = 0 ] || { tail -n 20 "$dir/runs/b/logs/container-colcos-check-b-arena.log" >&2; fail "(b) the arena: exit status $rc (above)"; }
compare b "$dir/runs/b"

# --- (c) compose.yaml, unchanged, in a namespace without uplink ------------------------
say "(c) docker/compose.yaml (${services[*]}) in a network namespace with no uplink"
# A copy beside its own runs/ (the file's ../runs volume); the same bytes as docker/.
mkdir -p "$dir/compose/docker" "$dir/compose/runs"
cp "$root/docker/compose.yaml" "$dir/compose/docker/compose.yaml"
unshare -n sleep infinity &
holder=$!
sleep 0.2
in_netns ip link set lo up
links="$(in_netns ip -o link show | awk -F': ' '{print $2}' | tr '\n' ' ')"
[ "$links" = "lo " ] || fail "(c) the namespace has more than loopback: $links"
compose=(podman-compose -p "$project" -f "$dir/compose/docker/compose.yaml")
# podman-compose 1.0.3 exits 255 once the first container stops, success or not: the
# arena's result.json and exit status say how the trial went.
in_netns timeout 300 "${compose[@]}" up --abort-on-container-exit > "$dir/logs/compose-up.log" 2>&1 || true
rc="$(podman inspect --format '{{.State.Status}} {{.State.ExitCode}}' "${project}_arena_1" 2>/dev/null ||
    echo "not created")"
for c in "${services[@]}"; do logs_of "${project}_${c}_1" "$dir/compose/runs/latest/logs"; done
in_netns "${compose[@]}" down > "$dir/logs/compose-down.log" 2>&1 || true
in_netns podman network rm -f "${project}_default" > /dev/null 2>&1 || true
[ "$rc" = "exited 0" ] || { tail -n 20 "$dir/logs/compose-up.log" >&2;
    fail "(c) the arena: $rc, not exited 0 (above: the end of $dir/logs/compose-up.log)"; }
compare c "$dir/compose/runs/latest"
