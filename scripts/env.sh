#!/usr/bin/env bash
# Source me: the environment every colcos script runs with (no installation).
colcos_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
COLCOS_VENV="${COLCOS_VENV:-$colcos_root/.venv}"
if [ -x "$COLCOS_VENV/bin/colcos-arena" ]; then
    export PATH="$COLCOS_VENV/bin:$PATH"
elif ! command -v colcos-arena >/dev/null 2>&1; then
    echo "colcos: colcos-arena not found; run ./run.sh --help once to install" >&2
    return 1 2>/dev/null || exit 1
fi
# DDS discovery stays on this host unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
colcos_log_format='[{severity}] [{name}]: {message}'
export RCUTILS_CONSOLE_OUTPUT_FORMAT="${RCUTILS_CONSOLE_OUTPUT_FORMAT:-$colcos_log_format}"
export PYTHONUNBUFFERED=1
