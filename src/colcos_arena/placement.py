"""Goal layout and the seeded initial placement: pure functions of the config and seed."""

from __future__ import annotations

import numpy as np

from colcos_interfaces_py.world import PAPER_GRIDS, WorldConfig
from colcos_arena.errors import ConfigError, PlacementError
from colcos_interfaces_py.seeding import placement_rng
from colcos_interfaces_py.spec import RobotSpec


def goal_grid(config: WorldConfig) -> tuple[int, int]:
    """(columns, rows) of the goal grid: the config's, or the paper's for the robot count."""
    if config.goals.grid is not None:
        return config.goals.grid
    return PAPER_GRIDS[config.robots.count]  # WorldConfig checked that the count has one


def goal_positions(config: WorldConfig) -> np.ndarray:
    """Goal centres ``[G, 2]`` (m): a grid centred in the arena, or the explicit list."""
    arena = config.arena
    if config.goals.positions is not None:
        goals = np.array(config.goals.positions, dtype=np.float64).reshape(-1, 2)
    else:
        cols, rows = goal_grid(config)
        sx, sy = config.goals.spacing_m
        xs = arena.width_m / 2 + (np.arange(cols) - (cols - 1) / 2) * sx
        ys = arena.height_m / 2 + (np.arange(rows) - (rows - 1) / 2) * sy
        goals = np.array([(x, y) for y in ys for x in xs], dtype=np.float64)
    outside = (goals[:, 0] <= 0) | (goals[:, 0] >= arena.width_m) | (goals[:, 1] <= 0) | (
        goals[:, 1] >= arena.height_m)
    if outside.any():
        raise ConfigError(f"goal {goals[outside][0].tolist()} lies outside the "
                          f"{arena.width_m} x {arena.height_m} m arena")
    return goals


def initial_poses(config: WorldConfig, spec: RobotSpec, seed: int | None = None,
                  goals: np.ndarray | None = None) -> np.ndarray:
    """Start poses ``[N, 3]`` (x, y, heading): explicit, or drawn from the trial's seed.

    Rejection sampling, robot by robot: uniform in the arena at least ``wall_clearance``
    from the walls (robot edge), ``gap`` from every placed robot (edge to edge) and
    ``goal_clearance`` from every goal (centre to centre); heading uniform in [-pi, pi).
    Each attempt takes three uniforms of the stream (x, y, heading). ``seed`` stands for
    ``config.trial.seed`` when given, ``goals`` for ``goal_positions(config)``.
    """
    if config.robots.poses is not None:
        return np.array(config.robots.poses, dtype=np.float64).reshape(-1, 3)
    rules = config.robots.placement
    arena = config.arena
    goals = goal_positions(config) if goals is None else goals
    rng = placement_rng(config.trial.seed if seed is None else seed)
    margin = spec.radius_m + rules.wall_clearance_m
    lo = np.array([margin, margin])
    hi = np.array([arena.width_m - margin, arena.height_m - margin])
    if (hi <= lo).any():
        raise PlacementError(f"wall_clearance_m {rules.wall_clearance_m!r} leaves no room in "
                             f"the {arena.width_m} x {arena.height_m} m arena")
    poses = np.zeros((config.robots.count, 3))
    attempts = 0
    spacing = 2 * spec.radius_m + rules.gap_m
    block = _Attempts(rng, lo, hi, goals, rules.goal_clearance_m)
    for i in range(config.robots.count):
        while True:
            attempts += 1
            if attempts > rules.max_attempts:
                raise PlacementError(
                    f"placed {i} of {config.robots.count} robots in {rules.max_attempts} "
                    "attempts: the placement rules (gap_m, goal_clearance_m, "
                    "wall_clearance_m) leave too little room")
            xy, heading, clear = block.next()
            if not clear:
                continue
            if i and (np.hypot(*(poses[:i, :2] - xy).T) < spacing).any():
                continue
            poses[i] = (xy[0], xy[1], heading)
            break
    return poses


class _Attempts:
    """Placement attempts drawn in blocks: the same uniforms, in the same order, as one
    ``rng.random(2)`` (x, y) and one ``rng.uniform(-pi, pi)`` (heading) per attempt."""

    _SIZE = 64

    def __init__(self, rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray,
                 goals: np.ndarray, clearance: float) -> None:
        self.rng, self.lo, self.hi, self.goals, self.clearance = rng, lo, hi, goals, clearance
        self.k = self._SIZE

    def next(self) -> tuple[np.ndarray, float, bool]:
        """(x, y), heading, and whether the point keeps clear of every goal."""
        if self.k == self._SIZE:
            u = self.rng.random((self._SIZE, 3))
            self.xy = self.lo + u[:, :2] * (self.hi - self.lo)
            self.heading = -np.pi + (np.pi - -np.pi) * u[:, 2]
            d = np.hypot(self.goals[None, :, 0] - self.xy[:, None, 0],
                         self.goals[None, :, 1] - self.xy[:, None, 1])
            self.clear = ~np.any(d < self.clearance, axis=1)
            self.k = 0
        k = self.k
        self.k += 1
        return self.xy[k], float(self.heading[k]), bool(self.clear[k])
