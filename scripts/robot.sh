#!/usr/bin/env bash
# Start one robot: scripts/robot.sh INDEX [SEED] [colcos-robot options] [--ros-args ...]
set -euo pipefail
if [ $# -lt 1 ] || ! [[ "$1" =~ ^[1-9][0-9]*$ ]]; then
    echo "usage: scripts/robot.sh INDEX [SEED] [colcos-robot options]  (INDEX >= 1)" >&2
    exit 2
fi
index="$1"; shift
seed=1
if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+$ ]]; then seed="$1"; shift; fi
source "$(dirname "$0")/env.sh"
exec colcos-robot "$@" --ros-args -r "__ns:=/robot_${index}" -p "seed:=${seed}"
