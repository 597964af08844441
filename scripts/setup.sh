#!/usr/bin/env bash
# Source me: creates .venv (if missing) and installs colcos with its pinned dependencies.
# Reinstalls only when pyproject.toml changed. Honours COLCOS_VENV and PYTHON;
# COLCOS_SETUP_DRY_RUN=1 prints what it would create and run instead (stdout), and stops there.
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
    if [ -n "${COLCOS_SETUP_DRY_RUN:-}" ]; then
        echo "colcos: would create $COLCOS_VENV with $py"
    else
        echo "colcos: creating $COLCOS_VENV with $py" >&2
        "$py" -m venv "$COLCOS_VENV" || { return 1 2>/dev/null || exit 1; }
    fi
fi
# COLCOS_EXTRAS: optional dependency groups of pyproject.toml to install too, comma-separated
# (test.sh: view). The stamp holds the pyproject hash and the groups installed with it; a
# run asking for no more groups than installed installs nothing.
stamp="$COLCOS_VENV/.colcos-installed"
want="$(sha256sum "$colcos_root/pyproject.toml" | cut -d' ' -f1)"
read -r have_hash have_extras 2>/dev/null < "$stamp" || { have_hash=""; have_extras=""; }
colcos_missing=""
colcos_extras="${COLCOS_EXTRAS:-}"
for extra in ${colcos_extras//,/ }; do
    case ",$have_extras," in *",$extra,"*) ;; *) colcos_missing=1 ;; esac
done
if [ "$have_hash" != "$want" ] || [ -n "$colcos_missing" ]; then
    [ "$have_hash" = "$want" ] || have_extras=""
    extras="$(printf '%s\n' ${have_extras//,/ } ${colcos_extras//,/ } | sort -u | paste -sd, -)"
    colcos_pip=("$COLCOS_VENV/bin/python" -m pip install --quiet)
    if [ -n "${COLCOS_SETUP_DRY_RUN:-}" ]; then
        echo "colcos: would run: ${colcos_pip[*]} --upgrade pip"
        echo "colcos: would run: ${colcos_pip[*]} -e $colcos_root${extras:+[$extras]}"
    else
        echo "colcos: installing colcos${extras:+[$extras]} and its pinned dependencies into" \
             "$COLCOS_VENV" >&2
        "${colcos_pip[@]}" --upgrade pip &&
        "${colcos_pip[@]}" -e "$colcos_root${extras:+[$extras]}" &&
        echo "$want $extras" > "$stamp" || {
            echo "colcos: installation failed" >&2; return 1 2>/dev/null || exit 1; }
    fi
elif [ -n "${COLCOS_SETUP_DRY_RUN:-}" ]; then
    echo "colcos: nothing to install: colcos${have_extras:+[$have_extras]} is installed in" \
         "$COLCOS_VENV"
fi
if [ -n "${COLCOS_SETUP_DRY_RUN:-}" ]; then
    unset have_hash have_extras colcos_missing colcos_extras extras extra colcos_pip
    return 0 2>/dev/null || exit 0
fi
# colcos's packages in the venv's ament index, for ros2 pkg and ros2 run
# (colcos_runtime/ament_index.py): made again after an installation, when it is missing, and
# when a module changed (the imports are the packages' dependencies).
colcos_ament="$COLCOS_VENV/.colcos-ament-index"
if ! cmp -s "$stamp" "$colcos_ament" ||
   [ ! -d "$COLCOS_VENV/share/ament_index/resource_index/colcos" ] ||
   [ -n "$(find "$colcos_root/src" -name '*.py' -newer "$colcos_ament" -print -quit)" ]; then
    { "$COLCOS_VENV/bin/colcos-ament-index" >/dev/null && cp "$stamp" "$colcos_ament"; } || {
        echo "colcos: registering colcos's packages in $COLCOS_VENV's ament index failed" >&2
        return 1 2>/dev/null || exit 1; }
fi
unset colcos_ament
unset have_hash have_extras colcos_missing colcos_extras extras extra colcos_pip
export PATH="$COLCOS_VENV/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
