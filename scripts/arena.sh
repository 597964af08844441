#!/usr/bin/env bash
# Start the arena node alone: scripts/arena.sh [colcos-arena options] [--ros-args ...]
set -euo pipefail
source "$(dirname "$0")/env.sh"
exec colcos-arena "$@"
