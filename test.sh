#!/usr/bin/env bash
# Sets itself up (.venv with pinned dependencies), then runs the whole test suite with pytest
# inside a loopback-only network namespace (unshare -n as root, unshare -rn otherwise) with a
# private /dev/shm (a mount namespace): Fast DDS shared-memory segments, which ROS uses
# between local processes, never meet another test run's or a left-over process's.
# Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
# The viewers' optional dependencies are under test too.
export COLCOS_EXTRAS="${COLCOS_EXTRAS:-view}"
source scripts/setup.sh
# Foxglove's own client libraries (npm, pinned by tests/foxglove_js/package-lock.json) for
# tests/test_view_foxglove_js.py, installed into .cache/foxglove-js here, where the registry
# is reachable (the namespace below has no network), and again only when the lock changes
# (installed.json: the lock of the last install that succeeded).
foxglove_js=.cache/foxglove-js
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
    echo "test.sh: node or npm is not installed: the Foxglove npm client test is skipped" >&2
elif ! cmp -s tests/foxglove_js/package-lock.json "$foxglove_js/installed.json"; then
    echo "test.sh: installing Foxglove's npm client into $foxglove_js (npm ci)"
    rm -rf "$foxglove_js" && mkdir -p "$foxglove_js"
    cp tests/foxglove_js/package.json tests/foxglove_js/package-lock.json "$foxglove_js/"
    if (cd "$foxglove_js" && npm ci --ignore-scripts --no-audit --no-fund >npm-ci.log 2>&1)
    then
        cp tests/foxglove_js/package-lock.json "$foxglove_js/installed.json"
    else
        echo "test.sh: npm ci of tests/foxglove_js failed (log: $foxglove_js/npm-ci.log);" \
             "the Foxglove npm client test will fail" >&2
    fi
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Type-check every message field rclpy sets (catches a wrong type at the line that sets it).
export ROS_PYTHON_CHECK_FIELDS="${ROS_PYTHON_CHECK_FIELDS:-1}"
# As root: a new network namespace; otherwise a user namespace mapping you to root in it.
if unshare -n -m true 2>/dev/null; then
    isolate=(unshare -n -m --)
elif unshare -rn -m true 2>/dev/null; then
    isolate=(unshare -rn -m --)
else
    echo "test.sh: neither 'unshare -n' nor 'unshare -rn' works here: the tests run their ROS" \
         "processes in a loopback-only network namespace (root, CAP_SYS_ADMIN or" \
         "unprivileged user namespaces needed)" >&2
    exit 1
fi
exec "${isolate[@]}" bash -c 'mount -t tmpfs -o mode=1777 tmpfs /dev/shm && ip link set lo up &&
    exec "$0" -m pytest "$@"' \
    "$COLCOS_VENV/bin/python" "$@"
