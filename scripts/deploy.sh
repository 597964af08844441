#!/usr/bin/env bash
# Run one deployment: the arena and N robot processes, then print the referee's summary.
set -uo pipefail

usage() {
    cat <<'USAGE'
usage: scripts/deploy.sh [options]

Starts one arena process and N robot processes (one OS process each), waits for the
arena to finish the trial, prints the summary and exits with the arena's exit status
(0 whether the deployment succeeded or not; non-zero for a crash or bad configuration;
3 when --foxglove's Foxglove SDK is not installed and cannot be, before anything starts).

options:
  --robots N          number of robots (default: the config's, 6 for the paper's world)
  --seed S            trial seed (default: the config's, 1 for the paper's world)
  --out DIR           run directory (default runs/<date>-<time>-seed<S>); logs in DIR/logs/
  --timing T          lockstep (deterministic) or realtime (default: the config's, lockstep)
  --no-repellent      single-pheromone ablation: no repellent, robots never release
  --sigma-a M         sigma of the attractive pheromone in metres (paper: 0.06)
  --sigma-r M         sigma of the repellent pheromone in metres (paper: 0.075)
  --config FILE       world YAML (see config/paper.yaml and docs/parameters.md)
  --grace S           seconds between SIGTERM and SIGKILL when stopping (default 3)
  --pace X            lockstep no faster than X times real time (0 < X <= 1000, e.g. 1 or
                      0.5), to watch the run live: the same trial, only slower; not with
                      realtime timing
  --no-plot           skip the figures (trajectories.png, heatmap.png via colcos-plot)
  --video             also write the trial's video DIR/trial.mp4 (colcos-plot --video), also
                      with --no-plot (colcos-plot then writes the figures too)
  --record            record the whole trial into DIR/bag (rosbag2, MCAP; colcos-bag info)
  --foxglove          serve the deployment to Foxglove (colcos-foxglove on ws://127.0.0.1:PORT;
                      layout docs/foxglove/colcos.json); with lockstep, add --pace 1 to watch it;
                      needs colcos's extra 'view' (the Foxglove SDK), which scripts/setup.sh
                      installs into its venv first if it is missing
  --foxglove-port P   its port (default 8765)
  --discovery-server  find each other through colcos-discovery-server on 127.0.0.1 (unicast,
                      loopback only) instead of the LOCALHOST range's peer list, which
                      limits one host to about 30 processes (automatic beyond 30 robots
                      in the LOCALHOST range without ROS_DISCOVERY_SERVER)
  -h, --help          show this help and exit

environment: ROS_DOMAIN_ID (default 0), ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST).
USAGE
}

robots="" seed="" out="" timing="" repellent=true sigma_a="" sigma_r="" config="" grace=3
plot=true video=false pace="" record=false discovery_server=false foxglove=false
foxglove_port=8765
need() { [ $# -ge 2 ] || { echo "deploy.sh: $1 needs a value" >&2; exit 2; }; }
while [ $# -gt 0 ]; do
    case "$1" in
        --robots) need "$@"; robots="$2"; shift 2 ;;
        --seed) need "$@"; seed="$2"; shift 2 ;;
        --out) need "$@"; out="$2"; shift 2 ;;
        --timing) need "$@"; timing="$2"; shift 2 ;;
        --mode) echo "deploy.sh: --mode is --timing (lockstep or realtime); the arena's mode" \
                     "(sim or rig) is the world's trial.mode" >&2; exit 2 ;;
        --no-repellent) repellent=false; shift ;;
        --sigma-a) need "$@"; sigma_a="$2"; shift 2 ;;
        --sigma-r) need "$@"; sigma_r="$2"; shift 2 ;;
        --config) need "$@"; config="$2"; shift 2 ;;
        --grace) need "$@"; grace="$2"; shift 2 ;;
        --pace) need "$@"; pace="$2"; shift 2 ;;
        --no-plot) plot=false; shift ;;
        --video) video=true; shift ;;
        --record) record=true; shift ;;
        --foxglove) foxglove=true; shift ;;
        --foxglove-port) need "$@"; foxglove_port="$2"; foxglove=true; shift 2 ;;
        --discovery-server) discovery_server=true; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "deploy.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    esac
done
case "$timing" in ""|lockstep|realtime) ;; *)
    echo "deploy.sh: --timing '$timing': expected lockstep or realtime" >&2; exit 2 ;; esac
[[ "$seed" =~ ^[0-9]*$ ]] || { echo "deploy.sh: --seed '$seed': expected an integer >= 0" >&2; exit 2; }
if [ -n "$robots" ] && ! [[ "$robots" =~ ^[1-9][0-9]*$ ]]; then
    echo "deploy.sh: --robots '$robots': expected an integer >= 1" >&2; exit 2
fi
if ! [[ "$foxglove_port" =~ ^[0-9]+$ ]] || [ "$foxglove_port" -gt 65535 ]; then
    echo "deploy.sh: --foxglove-port '$foxglove_port': expected a TCP port 0-65535" >&2; exit 2
fi
[[ "$grace" =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "deploy.sh: --grace '$grace': expected seconds" >&2; exit 2; }
if [ -n "$pace" ] && ! { [[ "$pace" =~ ^([0-9]+[.]?[0-9]*|[.][0-9]+)$ ]] &&
                         awk -v x="$pace" 'BEGIN {exit !(x > 0 && x <= 1000)}'; }; then
    echo "deploy.sh: --pace '$pace': expected a number > 0 and <= 1000 (times real time)" >&2
    exit 2
fi

source "$(dirname "$0")/env.sh" || exit 1
source "$(dirname "$0")/children.sh" || exit 1

sets=()
[ -n "$seed" ] && sets+=(--set "trial.seed=${seed}")
[ -n "$timing" ] && sets+=(--set "trial.timing=${timing}")
arena_args=()
[ -n "$config" ] && arena_args+=(--config "$config")
[ -n "$robots" ] && sets+=(--set "robots.count=${robots}")
[ -n "$sigma_a" ] && sets+=(--set "attractive.sigma_x_m=${sigma_a}" --set "attractive.sigma_y_m=${sigma_a}")
[ -n "$sigma_r" ] && sets+=(--set "repellent.sigma_x_m=${sigma_r}" --set "repellent.sigma_y_m=${sigma_r}")
[ "$repellent" = false ] && sets+=(--set "repellent.enabled=false")
arena_args+=("${sets[@]}")

# Validate everything before starting anything, and write the world as configured: the
# arena and every robot read that one file (the robots' controller and control period).
world="$(mktemp)"
check="$(colcos-arena "${arena_args[@]}" --check --save-config "$world")" || { rm -f "$world"; exit 2; }
field() { awk -v k="$1" '$1 == k {print $2}' <<<"$check"; }
n="$(field robots)" seed="$(field seed)" timing="$(field timing)"
if [ -n "$pace" ] && [ "$timing" != lockstep ]; then
    echo "deploy.sh: --pace '$pace': expected lockstep timing; the trial's timing is" \
         "$timing, which runs at real time already" >&2
    rm -f "$world"; exit 2
fi
# --foxglove needs the Foxglove SDK, colcos's optional extra 'view': colcos-foxglove --check
# exits with 3 (colcos_view.optional.MISSING_STATUS) without it. In scripts/setup.sh's venv
# it is installed here, with the network and before any ROS process starts; otherwise (or if
# that fails) the check's own line says which command installs it.
if $foxglove; then
    foxglove_check=(colcos-foxglove --check --port "$foxglove_port")
    foxglove_said="$("${foxglove_check[@]}" 2>&1)"
    foxglove_status=$?
    if [ "$foxglove_status" -eq 3 ] && [ -x "$COLCOS_VENV/bin/colcos-arena" ]; then
        echo "deploy: --foxglove needs the Foxglove SDK (colcos's extra 'view': about 790 MB," \
             "270 MB to download); scripts/setup.sh installs what is missing"
        COLCOS_EXTRAS=view source "$(dirname "$0")/setup.sh"
        "${foxglove_check[@]}"
        foxglove_status=$?
    elif [ "$foxglove_status" -ne 0 ]; then
        echo "$foxglove_said" >&2
    fi
    [ "$foxglove_status" -eq 0 ] || { rm -f "$world"; exit "$foxglove_status"; }
fi
: "${out:=runs/$(date +%Y%m%d-%H%M%S)-seed${seed}}"

mkdir -p "$out/logs" || { rm -f "$world"; exit 1; }
mv "$world" "$out/world.yaml" || exit 1
arena_args=(--config "$out/world.yaml" --out "$out")
[ -n "$pace" ] && arena_args+=(--pace "$pace")
robot_args=(--config "$out/world.yaml")
rm -f "$out/result.json"  # never summarise an earlier run's result
rm -f "$out/logs/recorder-matched.txt"  # nor wait on an earlier recorder's matches
pids=()
robot_pids=()
follower=""
recorder=""
# The recorder gets 10 s to close its bag (colcos-bag recover DIR/bag if killed).
stop_recorder() {
    [ -n "$recorder" ] || return 0
    kill -TERM "$recorder" 2>/dev/null
    for t in $(seq 1 100); do kill -0 "$recorder" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$recorder" 2>/dev/null
    wait "$recorder" 2>/dev/null
    recorder=""
}
on_signal() {
    echo "deploy.sh: interrupted; stopping the arena and ${n} robots" >&2
    stop_recorder
    stop_all
    kill "$follower" 2>/dev/null
    wait 2>/dev/null
    # Every run directory says what happened: the arena records an interruption itself;
    # one that came before the arena was up (no result from it) is recorded here.
    if [ ! -f "$out/result.json" ]; then
        colcos-arena --config "$out/world.yaml" --out "$out" --record-interruption launch \
            2>>"$out/logs/deploy.log"
    fi
    [ -f "$out/result.json" ] && colcos-summary "$out"
    exit "$1"
}
trap 'on_signal 130' INT
trap 'on_signal 143' TERM
trap 'on_signal 129' HUP
trap 'on_signal 131' QUIT
trap 'stop_recorder; stop_all' EXIT  # whatever ends this script, no child outlives it

start_robots() {
    for i in $(seq 1 "$n"); do
        colcos-robot "${robot_args[@]}" --ros-args -r "__ns:=/robot_${i}" -p "seed:=${seed}" \
            > "$out/logs/robot_${i}.log" 2>&1 &
        pids+=("$!")
        robot_pids+=("$!")
    done
}
# Wait until the recorder has matched every robot's wheel_cmd (its --matched-file lists
# each topic whose publishers it has all matched, one a line).
recorder_matched() {
    local i
    for i in $(seq 1 "$n"); do
        grep -qxF "/robot_${i}/wheel_cmd" "$out/logs/recorder-matched.txt" 2>/dev/null || return 1
    done
}
wait_recorder() {
    for t in $(seq 1 300); do
        recorder_matched && return 0
        kill -0 "$recorder" 2>/dev/null || { echo "deploy.sh: the recorder failed (see $out/logs/bag.log)" >&2; return 1; }
        sleep 0.1
    done
    echo "deploy.sh: the recorder has not matched every robot's wheel_cmd in 30 s" \
         "(see $out/logs/bag.log); going on" >&2
}

echo "deploy: arena + ${n} robots, seed ${seed}, ${timing}${pace:+ at most ${pace}x real time};" \
     "run directory ${out}"
# The LOCALHOST range finds at most about 32 processes on one host: beyond 30 robots the
# run would never start, so the discovery server comes by itself (still loopback only).
if ! $discovery_server && [ -z "${ROS_DISCOVERY_SERVER:-}" ] &&
   [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = LOCALHOST ] && [ "$n" -gt 30 ]; then
    echo "deploy: ${n} robots are more than the LOCALHOST discovery range finds; using --discovery-server"
    discovery_server=true
fi
if $discovery_server; then
    # Started first and stopped with the others; every process below is its client.
    address="$(colcos-discovery-server --address)" || exit 2
    colcos-discovery-server > "$out/logs/discovery_server.log" 2>&1 &
    pids+=("$!")
    wait_started "${pids[-1]}" "$out/logs/discovery_server.log" "listening on" \
        "the discovery server"
    export ROS_DISCOVERY_SERVER="$address"
    echo "deploy: discovery through the server on $address"
fi
if $foxglove; then
    # Up before the arena, so that a client sees the whole trial; stopped with the others.
    # Through a discovery server it must see every topic (a super client, as the recorder).
    super_client=()
    [ -n "${ROS_DISCOVERY_SERVER:-}" ] && super_client=(ROS_SUPER_CLIENT=TRUE)
    # With --world the bridge takes the clients' time from the trial's timing (lockstep: sim
    # time), not from the graph, where the robots (up first with --record) have no /clock.
    env "${super_client[@]}" colcos-foxglove --port "$foxglove_port" --world "$out/world.yaml" \
        > "$out/logs/foxglove.log" 2>&1 &
    pids+=("$!")
    wait_started "${pids[-1]}" "$out/logs/foxglove.log" "Foxglove WebSocket server on" \
        "colcos-foxglove"
    echo "deploy: Foxglove on ws://127.0.0.1:${foxglove_port} (Open connection > Foxglove" \
         "WebSocket; layout docs/foxglove/colcos.json)"
    if [ "$timing" = lockstep ] && [ -z "$pace" ]; then
        echo "deploy: a lockstep run at full speed ends in seconds; --pace 1 runs it at real time"
    fi
fi
if $record; then
    # Recorder first, then the robots (they wait for the arena): the recorder holds every
    # robot's wheel_cmd before the arena exists, the arena starts the trial only once the
    # recorder listens to all its topics, and in lockstep a step is over only once the
    # recorder has every message of it (--wait-for-recorder), so nothing is missed.
    # Through a discovery server a plain client learns only the topics it has endpoints
    # on; the recorder must see them all (a super client).
    super_client=()
    [ -n "${ROS_DISCOVERY_SERVER:-}" ] && super_client=(ROS_SUPER_CLIENT=TRUE)
    env "${super_client[@]}" colcos-bag record -o "$out/bag" --all \
        --exclude '^/(rosout|parameter_events)$' \
        --matched-file "$out/logs/recorder-matched.txt" > "$out/logs/bag.log" 2>&1 &
    recorder=$!
    start_robots
    wait_recorder
    arena_args+=(--wait-for-recorder)
fi
colcos-arena "${arena_args[@]}" > "$out/logs/arena.log" 2>&1 &
arena=$!
pids+=("$arena")
# Progress on the terminal: follow the arena's log until the arena exits.
tail -n +1 -F --pid="$arena" "$out/logs/arena.log" 2>/dev/null &
follower=$!
$record || start_robots

# Wait for the arena; a robot dying first is reported (the arena marks it unresponsive).
# The robots go as soon as the trial is over (its result.json is there, or the arena has
# exited): one without readings for a while sends a zero command (holding still), which is
# no message of the trial and must not reach the bag while the arena and the recorder finish.
while kill -0 "$arena" 2>/dev/null && [ ! -f "$out/result.json" ]; do sleep 0.1; done
for pid in "${robot_pids[@]}"; do kill -TERM "$pid" 2>/dev/null; done
wait "$arena"
rc=$?
wait "$follower" 2>/dev/null
stop_recorder  # before stop_all, which waits for every child
stop_all
if [ "$rc" -ne 0 ]; then
    echo "deploy.sh: the arena exited with status $rc (see $out/logs/arena.log)" >&2
fi
[ -f "$out/result.json" ] && colcos-summary "$out"
$record && grep -E '^(Messages|Duration):' "$out/logs/bag.log" | sed "s#^#bag $out/bag: #"
plot_cmd=(colcos-plot "$out")
$video && plot_cmd+=(--video)
if { $plot || $video; } && [ -f "$out/trajectory.csv" ]; then
    "${plot_cmd[@]}" || echo "deploy.sh: ${plot_cmd[*]} failed (the run itself is complete)" >&2
fi
exit "$rc"
