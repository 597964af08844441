#!/usr/bin/env bash
# Source me: creates .venv (if missing) and installs colcos with its pinned dependencies.
# Reinstalls only when pyproject.toml changed. Honours COLCOS_VENV and PYTHON.
colcos_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
COLCOS_VENV="${COLCOS_VENV:-$colcos_root/.venv}"
if [ ! -x "$COLCOS_VENV/bin/python" ]; then
    py="${PYTHON:-}"
    if [ -z "$py" ]; then
        for candidate in python3.11 python3; do
            if command -v "$candidate" >/dev/null 2>&1 &&
               "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
                py="$candidate"; break
            fi
        done
    fi
    if [ -z "$py" ]; then
        echo "colcos: Python 3.11 is needed (the ROS 2 Jazzy wheels exist only for it);" \
             "set PYTHON=/path/to/python3.11" >&2
        return 1 2>/dev/null || exit 1
    fi
    echo "colcos: creating $COLCOS_VENV with $py" >&2
    "$py" -m venv "$COLCOS_VENV" || { return 1 2>/dev/null || exit 1; }
fi
stamp="$COLCOS_VENV/.colcos-installed"
want="$(sha256sum "$colcos_root/pyproject.toml" | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    echo "colcos: installing colcos and its pinned dependencies into $COLCOS_VENV" >&2
    "$COLCOS_VENV/bin/python" -m pip install --quiet --upgrade pip &&
    "$COLCOS_VENV/bin/python" -m pip install --quiet -e "$colcos_root" &&
    echo "$want" > "$stamp" || { echo "colcos: installation failed" >&2; return 1 2>/dev/null || exit 1; }
fi
export PATH="$COLCOS_VENV/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
