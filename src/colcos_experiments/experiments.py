"""The paper's experiments as sweep points, and users' own grids from YAML."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from colcos_interfaces_py import world as world_config
from colcos_arena import placement
from colcos_interfaces_py.world import PAPER_GRIDS, WorldConfig
from colcos_experiments.errors import SweepError
from colcos_interfaces_py.errors import ConfigError

PAPER_EXPERIMENTS = ("ablation", "swarm-size", "diffusion")
EXPERIMENTS = (*PAPER_EXPERIMENTS, "paper", "custom")


@dataclass(frozen=True)
class Point:
    """One point of a sweep: a world and the parameters that make it differ from the base."""

    experiment: str
    params: dict[str, Any]
    config: WorldConfig = field(repr=False)

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.params.items())


def _point(experiment: str, params: dict[str, Any], overrides: dict[str, Any],
           base: WorldConfig) -> Point:
    try:
        cfg = world_config.with_overrides(base, overrides)
    except ConfigError as err:
        raise SweepError(f"{experiment} point {params}: {err}") from err
    goals = len(placement.goal_positions(cfg))
    if cfg.robots.count > goals:
        raise SweepError(f"{experiment} point {params}: robots.count = {cfg.robots.count} is "
                         f"larger than the {goals} goals")
    return Point(experiment, params, cfg)


def _sigma(value: float, kind: str) -> dict[str, float]:
    return {f"{kind}.sigma_x_m": value, f"{kind}.sigma_y_m": value}


def paper_points(name: str, base: WorldConfig) -> list[Point]:
    """Points of one of the paper's simulated experiments (digest: B, C-sim, D-sim)."""
    if name == "ablation":  # Fig. 9: N = 6, with and without repellent
        return [_point(name, {"repellent": r}, {"robots.count": 6, "goals.grid": None,
                                                "repellent.enabled": r}, base)
                for r in (True, False)]
    if name == "swarm-size":  # Fig. 10a: N = 2 ... 12 on grids 2x1 ... 4x3
        return [_point(name, {"robots": n}, {"robots.count": n, "goals.grid": None,
                                             **_sigma(0.06, "attractive"),
                                             **_sigma(0.075, "repellent")}, base)
                for n in sorted(PAPER_GRIDS)]
    if name == "diffusion":  # Fig. 10c: N = 6, sigma_A = 5 ... 8 cm, sigma_R = sigma_A + 1.5
        return [_point(name, {"sigma_a_m": s, "sigma_r_m": round(s + 0.015, 6)},
                       {"robots.count": 6, "goals.grid": None, **_sigma(s, "attractive"),
                        **_sigma(round(s + 0.015, 6), "repellent")}, base)
                for s in (0.05, 0.06, 0.07, 0.08)]
    if name == "paper":
        return [p for sub in PAPER_EXPERIMENTS for p in paper_points(sub, base)]
    raise SweepError(f"experiment {name!r}: expected one of {', '.join(EXPERIMENTS)}")


def custom_points(spec_path: Path, base: WorldConfig) -> list[Point]:
    """Points of a YAML spec ``{name: str, base: {world keys}, grid: {dotted.key: [values]}}``.

    The grid is the Cartesian product of its value lists (in the order given).
    """
    try:
        spec = yaml.safe_load(spec_path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as err:
        raise SweepError(f"sweep spec {str(spec_path)!r} cannot be read: {err}") from err
    if not isinstance(spec, dict):
        raise SweepError(f"sweep spec {str(spec_path)!r}: expected a mapping")
    unknown = sorted(set(spec) - {"name", "base", "grid"})
    if unknown:
        raise SweepError(f"sweep spec key {unknown[0]!r} is unknown; valid keys: base, grid, "
                         "name")
    name = str(spec.get("name", "custom"))
    base_overrides = spec.get("base") or {}
    grid = spec.get("grid")
    if not isinstance(base_overrides, dict):
        raise SweepError(f"sweep spec base = {base_overrides!r}: expected a mapping of keys")
    if not isinstance(grid, dict) or not grid:
        raise SweepError(f"sweep spec grid = {grid!r}: expected a mapping of keys to lists")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"sweep spec grid.{key} = {values!r}: expected a non-empty list")
    try:
        base = world_config.with_overrides(base, base_overrides)
    except ConfigError as err:
        raise SweepError(f"sweep spec base: {err}") from err
    keys = list(grid)
    return [_point(name, dict(zip(keys, combo)), dict(zip(keys, combo)), base)
            for combo in itertools.product(*(grid[k] for k in keys))]
