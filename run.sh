#!/usr/bin/env bash
# The main job: the paper's six-robot deployment (both pheromones, lockstep, seed 1).
# Sets itself up on first use (.venv with pinned dependencies). Options go to scripts/deploy.sh,
# which installs what an option needs besides (--foxglove: the extra 'view') before it starts.
set -euo pipefail
root="$(cd "$(dirname "$0")" && pwd)"  # relative --out / --config stay relative to here
source "$root/scripts/setup.sh"
exec "$root/scripts/deploy.sh" "$@"
