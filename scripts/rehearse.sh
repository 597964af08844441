#!/usr/bin/env bash
# Rehearse the real rig on one machine: every driver real, only the physical world emulated.
set -uo pipefail

usage() {
    cat <<'USAGE'
usage: scripts/rehearse.sh [options] [twin options]

Starts colcos-twin (the screen's light, the robots' bodies, the radio on a pseudo-terminal,
the camera), colcos-display (SDL dummy video driver), calibrates colcos-tracker from a twin
camera frame of the display's corner markers with the real calibration command, then starts
the tracker, colcos-serial-bridge on the twin's terminal, N colcos-robot processes and
colcos-arena in rig mode (real time). Waits for the referee, stops every child (SIGTERM,
then SIGKILL after --grace), and writes DIR/result.json, DIR/logs/, the figures and
DIR/rehearsal.json (tracker error against the truth, lost robots, camera frames, latencies,
radio frames, CPU per process), which it prints. Exit status: the arena's (0 for a refereed
trial, succeeded or not: result.json's "success" says which; 1 a failed start-up or run),
2 for bad input.

options:
  --robots N          number of robots (default: the world's)
  --seed S            trial seed (default: the world's)
  --out DIR           run directory (default runs/<date>-<time>-rehearsal-seed<S>)
  --config FILE       world YAML (default: the paper's world); rig mode, real time
  --rig FILE          rig YAML (default: made for the world, colcos-twin rig-yaml)
  --twin FILE         twin YAML (camera, sensors, radio, faults; docs/rig.md, "Rehearsal";
                      default config/rehearsal-twin.yaml: a 1280 x 720 camera at 10 Hz)
  --grace S           seconds between SIGTERM and SIGKILL when stopping (default 3)
  --no-plot           skip the figures
  -h, --help          show this help and exit
twin options (each may repeat):
  --set SECTION.KEY=VALUE   a key of the twin YAML, e.g. radio.loss=0.05, camera.rate_hz=5
  --hide ROBOT:FROM:FOR     hide ROBOT's marker FOR s from FROM s after the trial starts
  --silent ROBOT:FROM       ROBOT's radio goes silent FROM s after the trial starts
  --restart-display AT      stop the display AT s after the trial starts and start it again

environment: ROS_DOMAIN_ID (default 0), ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST).
USAGE
}

robots="" seed="" out="" config="" rig="" twin="" grace=3 plot=true restart_at=""
twin_args=()
need() { [ $# -ge 2 ] || { echo "rehearse.sh: $1 needs a value" >&2; exit 2; }; }
while [ $# -gt 0 ]; do
    case "$1" in
        --robots) need "$@"; robots="$2"; shift 2 ;;
        --seed) need "$@"; seed="$2"; shift 2 ;;
        --out) need "$@"; out="$2"; shift 2 ;;
        --config) need "$@"; config="$2"; shift 2 ;;
        --rig) need "$@"; rig="$2"; shift 2 ;;
        --twin) need "$@"; twin="$2"; shift 2 ;;
        --grace) need "$@"; grace="$2"; shift 2 ;;
        --no-plot) plot=false; shift ;;
        --set|--hide|--silent) need "$@"; twin_args+=("$1" "$2"); shift 2 ;;
        --restart-display) need "$@"; restart_at="$2"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "rehearse.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    esac
done
[[ "$seed" =~ ^[0-9]*$ ]] || { echo "rehearse.sh: --seed '$seed': expected an integer >= 0" >&2; exit 2; }
if [ -n "$robots" ] && ! [[ "$robots" =~ ^[1-9][0-9]*$ ]]; then
    echo "rehearse.sh: --robots '$robots': expected an integer >= 1" >&2; exit 2
fi
[[ "$grace" =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "rehearse.sh: --grace '$grace': expected seconds" >&2; exit 2; }
if [ -n "$restart_at" ] && ! [[ "$restart_at" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    echo "rehearse.sh: --restart-display '$restart_at': expected seconds after the trial's start" >&2
    exit 2
fi

source "$(dirname "$0")/env.sh" || exit 1
source "$(dirname "$0")/children.sh" || exit 1

# The world in rig mode and real time, checked before anything starts.
sets=(--set trial.mode=rig --set trial.timing=realtime)
[ -n "$seed" ] && sets+=(--set "trial.seed=${seed}")
[ -n "$robots" ] && sets+=(--set "robots.count=${robots}")
arena_args=()
[ -n "$config" ] && arena_args+=(--config "$config")
world="$(mktemp)"
check="$(colcos-arena "${arena_args[@]}" "${sets[@]}" --check --save-config "$world")" ||
    { rm -f "$world"; exit 2; }
field() { awk -v k="$1" '$1 == k {print $2}' <<<"$check"; }
n="$(field robots)" seed="$(field seed)"
: "${out:=runs/$(date +%Y%m%d-%H%M%S)-rehearsal-seed${seed}}"
mkdir -p "$out/logs" || { rm -f "$world"; exit 1; }
mv "$world" "$out/world.yaml" || exit 1
rm -f "$out/result.json" "$out/rehearsal.json" "$out/twin.json"
if [ -n "$rig" ]; then
    cp "$rig" "$out/rig.yaml" || exit 2
else
    colcos-twin rig-yaml --world "$out/world.yaml" -o "$out/rig.yaml" || exit 2
fi
[ -n "$twin" ] || twin="$(dirname "$0")/../config/rehearsal-twin.yaml"
twin_cfg=(--config "$twin")
# The bridge is calibrated to the twin's sensors, as a lab measures its robots once.
colcos-twin bridge-yaml "${twin_cfg[@]}" "${twin_args[@]}" -o "$out/bridge.yaml" || exit 2
radio=()
for i in $(seq 1 "$n"); do radio+=(--robot "robot_${i}=${i}"); done

pids=()
declare -A pid_of=()
started=$(date +%s.%N)
start() {  # name, command...: a child in the background, its log in DIR/logs/name.log
    local name="$1"; shift
    "$@" > "$out/logs/${name}.log" 2>&1 &
    pids+=("$!")
    pid_of[$name]=$!
}
# CPU seconds (user + system) and wall seconds of every child still running, into
# DIR/logs/cpu.txt ("name cpu_s wall_s"), read before they are stopped.
record_cpu() {
    local name pid stat rest tick uptime
    tick=$(getconf CLK_TCK)
    uptime=$(cut -d' ' -f1 /proc/uptime)
    : > "$out/logs/cpu.txt"
    for name in "${!pid_of[@]}"; do
        pid=${pid_of[$name]}
        stat=$(cat "/proc/$pid/stat" 2>/dev/null) || continue
        rest=${stat##*) }
        awk -v name="$name" -v tick="$tick" -v up="$uptime" '{
            printf "%s %.2f %.2f\n", name, ($12 + $13) / tick, up - $20 / tick }' \
            <<<"$rest" >> "$out/logs/cpu.txt"
    done
}
on_signal() {
    echo "rehearse.sh: interrupted; stopping every process of the rehearsal" >&2
    stop_all
    exit "$1"
}
trap 'on_signal 130' INT
trap 'on_signal 143' TERM
trap 'on_signal 129' HUP
trap 'stop_all' EXIT
display() {  # the display, with the calibration markers or without
    SDL_VIDEODRIVER=dummy start "$1" colcos-display --config "$out/rig.yaml" --ros-args \
        -p "calibration_markers:=$2" -p surface_period_s:=0.5
}

echo "rehearse: twin + display + tracker + serial bridge + ${n} robots + arena (rig mode," \
     "real time), seed ${seed}; run directory ${out}"
start twin colcos-twin --rig "$out/rig.yaml" --world "$out/world.yaml" --pty "$out/radio" \
    --report "$out/twin.json" "${twin_cfg[@]}" "${twin_args[@]}"
wait_started "${pid_of[twin]}" "$out/logs/twin.log" "twin of" "colcos-twin" 30
display display-calibration true
wait_started "${pid_of[display-calibration]}" "$out/logs/display-calibration.log" "display" \
    "colcos-display" 30

echo "rehearse: calibrating the tracker from a camera frame of the display's markers"
calibrated=false
for attempt in 1 2 3 4 5 6 7 8 9 10; do
    if colcos-tracker snapshot "$out/calibration-frame.png" --skip 2 --timeout 10 \
            >> "$out/logs/calibration.log" 2>&1 &&
       colcos-tracker calibrate "$out/calibration-frame.png" -o "$out/calibration.yaml" \
            --config "$out/rig.yaml" >> "$out/logs/calibration.log" 2>&1; then
        calibrated=true
        break
    fi
    sleep 0.5
done
$calibrated || { echo "rehearse.sh: calibration failed (see $out/logs/calibration.log)" >&2; exit 1; }
grep "calibration written" "$out/logs/calibration.log" | tail -1 | sed 's/^/rehearse: /'
kill -TERM "${pid_of[display-calibration]}" 2>/dev/null
wait "${pid_of[display-calibration]}" 2>/dev/null
unset 'pid_of[display-calibration]'
display display false

start tracker colcos-tracker --config "$out/rig.yaml" --calibration "$out/calibration.yaml"
start bridge colcos-serial-bridge --config "$out/bridge.yaml" --port "$out/radio" "${radio[@]}"
for i in $(seq 1 "$n"); do
    start "robot_${i}" colcos-robot --config "$out/world.yaml" --ros-args \
        -r "__ns:=/robot_${i}" -p "seed:=${seed}"
done
# The trial starts once the bridge and the twin hear /arena/status: the bridge passes readings
# and commands only while the trial runs, and the twin dates its faults from the start.
colcos-arena --config "$out/world.yaml" --out "$out" --wait-for-status-listener serial_bridge \
    --wait-for-status-listener twin > "$out/logs/arena.log" 2>&1 &
arena=$!
pids+=("$arena")
pid_of[arena]=$arena
tail -n +1 -F --pid="$arena" "$out/logs/arena.log" 2>/dev/null &
follower=$!

if [ -n "$restart_at" ]; then
    # The display restarted mid-trial: it gets the current image again (transient local).
    wait_started "$arena" "$out/logs/arena.log" "trial starts" "the trial" 120
    sleep "$restart_at"
    if kill -0 "$arena" 2>/dev/null && [ ! -f "$out/result.json" ]; then
        echo "rehearse: restarting the display"
        kill -TERM "${pid_of[display]}" 2>/dev/null
        wait "${pid_of[display]}" 2>/dev/null
        display display-restarted false
    fi
fi
while kill -0 "$arena" 2>/dev/null && [ ! -f "$out/result.json" ]; do sleep 0.1; done
record_cpu
wait "$arena"
rc=$?
wait "$follower" 2>/dev/null
stop_all
if [ "$rc" -ne 0 ]; then
    echo "rehearse.sh: the arena exited with status $rc (see $out/logs/arena.log)" >&2
fi
[ -f "$out/result.json" ] && colcos-summary "$out"
plot_args=()
$plot || plot_args=(--no-plot)
colcos-twin report "$out" "${plot_args[@]}" || echo "rehearse.sh: no rehearsal report" >&2
if $plot && [ -f "$out/trajectory.csv" ]; then
    colcos-plot "$out" || echo "rehearse.sh: colcos-plot failed (the run itself is complete)" >&2
fi
exit "$rc"
