"""Worlds for the scaling benchmark: the paper's arena and goal density, grown with N."""

from __future__ import annotations

import math

from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.world import WorldConfig

PAPER_ROBOTS = 10  # the paper's 5 x 2 grid in its 1.43 x 0.80 m arena


def scaled_world(robots: int, base: WorldConfig | None = None) -> WorldConfig:
    """N robots and N goals; arena sides grown by sqrt(N / 10), goals on a 22 cm grid.

    The sensors read the analytic field (no 8-bit screen), so that the field sum itself,
    through the cell search, is what is measured; the screen keeps 1920 x 1080 pixels.
    """
    base = base or world_config.load(None)
    grow = math.sqrt(robots / PAPER_ROBOTS)
    width, height = base.arena.width_m * grow, base.arena.height_m * grow
    target = math.sqrt(robots * width / height)  # columns for square cells
    cols = min((c for c in range(1, robots + 1) if robots % c == 0),
               key=lambda c: abs(c - target))
    rows = robots // cols
    return world_config.with_overrides(base, {
        "arena.width_m": width, "arena.height_m": height,
        "robots.count": robots, "goals.grid": [cols, rows],
        "trial.sensing": "analytic"})
