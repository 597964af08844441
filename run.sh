#!/usr/bin/env bash
# The main job: the paper's six-robot deployment (both pheromones, lockstep, seed 1).
# Sets itself up on first use (.venv with pinned dependencies). Options go to scripts/deploy.sh.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
exec scripts/deploy.sh "$@"
