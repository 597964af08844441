#!/usr/bin/env bash
# Source me (deploy.sh, rehearse.sh): the children of a launcher script. Each script keeps
# the PIDs of its children in the array `pids` and the seconds between SIGTERM and SIGKILL
# in `grace`.

# Every child (also one started just before a signal, not yet listed) gets SIGTERM, then
# SIGKILL after $grace s; all are reaped, and the list emptied (a later call, e.g. from an
# EXIT trap, must not signal their reused PIDs).
stop_all() {
    local pid alive t
    pids+=($(jobs -p))
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null; done
    for t in $(seq 1 $(awk "BEGIN {print int($grace * 10) + 1}")); do
        alive=0
        for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
        [ "$alive" = 0 ] && break
        sleep 0.1
    done
    for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null; done
    wait 2>/dev/null
    pids=()
}

# wait_started PID LOG TEXT WHAT [SECONDS]: wait until TEXT is in LOG; if the child PID
# exits first or SECONDS (default 15) pass, say that WHAT did not start, stop every child
# and exit 1.
wait_started() {
    local t
    for t in $(seq 1 $(awk "BEGIN {print int(${5:-15} * 10)}")); do
        grep -q "$3" "$2" 2>/dev/null && return 0
        kill -0 "$1" 2>/dev/null || break
        sleep 0.1
    done
    echo "$(basename "$0"): $4 did not start (see $2)" >&2
    stop_all
    exit 1
}
