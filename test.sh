#!/usr/bin/env bash
# Sets itself up (.venv with pinned dependencies), then runs the whole test suite with pytest
# inside a loopback-only network namespace (needs root or CAP_SYS_ADMIN for unshare -n).
# Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if ! unshare -n true 2>/dev/null; then
    echo "test.sh: 'unshare -n' failed: the tests run their ROS processes in a loopback-only" \
         "network namespace and need root (or CAP_SYS_ADMIN)" >&2
    exit 1
fi
exec unshare -n -- bash -c 'ip link set lo up && exec "$0" -m pytest "$@"' \
    "$COLCOS_VENV/bin/python" "$@"
