"""Goal layout and the seeded initial placement: pure functions of the config and seed."""

from __future__ import annotations

import math

import numpy as np

from colcos_arena.errors import ConfigError, PlacementError
from colcos_interfaces_py.seeding import placement_rng
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import PAPER_GRIDS, WorldConfig


def goal_grid(config: WorldConfig) -> tuple[int, int] | None:
    """(columns, rows) of the goal grid: the config's, or the paper's for the robot count;
    None where neither gives one (the compact layout, :func:`goal_rows`)."""
    if config.goals.grid is not None:
        return config.goals.grid
    return PAPER_GRIDS.get(config.robots.count)


def compact_rows(count: int, max_cols: int) -> list[int]:
    """Goals per row of the compact layout of ``count`` goals: the paper's pattern (one row
    for one or two goals, else two rows along the arena's length) with as few rows as hold
    ``count`` at ``max_cols`` goals a row, the goals spread evenly and the longer rows
    first (``compact_rows(7, 7) == [4, 3]``, ``compact_rows(15, 7) == [5, 5, 5]``)."""
    if count < 1:
        raise ConfigError(f"goal count {count!r}: expected >= 1")
    rows = 1 if count <= 2 else max(2, -(-count // max(1, max_cols)))
    base, longer = divmod(count, rows)
    return [base + 1] * longer + [base] * (rows - longer)


def _max_cols(config: WorldConfig) -> int:
    """How many goals one row holds inside the arena at the configured x spacing."""
    width, sx = config.arena.width_m, config.goals.spacing_m[0]
    return max(1, math.ceil(width / sx))  # (cols - 1) * sx < width: strictly inside


def goal_rows(config: WorldConfig) -> list[int]:
    """Goals per row, from the arena's near edge (y = 0) up: the grid's (columns in every
    row), or for a robot count without one (the paper has grids for 2, 4, ..., 12) the
    compact layout of that many goals."""
    grid = goal_grid(config)
    if grid is not None:
        cols, rows = grid
        return [cols] * rows
    return compact_rows(config.robots.count, _max_cols(config))


def _layout(rows: list[int], config: WorldConfig) -> np.ndarray:
    """Goal centres ``[G, 2]`` of rows of ``rows[j]`` goals, each row and the rows centred in
    the arena at the configured spacing."""
    arena = config.arena
    sx, sy = config.goals.spacing_m
    ys = arena.height_m / 2 + (np.arange(len(rows)) - (len(rows) - 1) / 2) * sy
    goals = []
    for y, cols in zip(ys, rows):
        xs = arena.width_m / 2 + (np.arange(cols) - (cols - 1) / 2) * sx
        goals += [(x, y) for x in xs]
    return np.array(goals, dtype=np.float64)


def _inside(goals: np.ndarray, config: WorldConfig) -> np.ndarray:
    arena = config.arena
    return ((goals[:, 0] > 0) & (goals[:, 0] < arena.width_m) & (goals[:, 1] > 0)
            & (goals[:, 1] < arena.height_m))


def goal_positions(config: WorldConfig) -> np.ndarray:
    """Goal centres ``[G, 2]`` (m): the explicit list, or rows centred in the arena
    (:func:`goal_rows`). Every goal must lie inside the arena."""
    arena = config.arena
    if config.goals.positions is not None:
        goals = np.array(config.goals.positions, dtype=np.float64).reshape(-1, 2)
    else:
        goals = _layout(goal_rows(config), config)
    outside = ~_inside(goals, config)
    if outside.any():
        where = f"goal {goals[outside][0].tolist()} lies outside the {arena.width_m} x " \
                f"{arena.height_m} m arena"
        if config.goals.positions is None and goal_grid(config) is None:
            fits = [n for n in range(1, config.robots.count)
                    if _inside(_layout(compact_rows(n, _max_cols(config)), config),
                               config).all()]
            raise ConfigError(
                f"world.robots.count = {config.robots.count}: the compact goal layout "
                f"(rows {goal_rows(config)}, spacing "
                f"{list(config.goals.spacing_m)} m) does not fit: {where}; at most "
                f"{max(fits, default=0)} robots fit it; set goals.grid, goals.positions or a "
                "smaller goals.spacing_m")
        raise ConfigError(where)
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
