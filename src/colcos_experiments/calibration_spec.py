"""The calibration spec (``colcos-calibrate SPEC``): open parameters, points, targets.

Every key is checked when the spec is read; an error names the key, the value and what
was expected. ``docs/calibration.md`` ("The calibration search") documents the format.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from colcos_experiments.calibration_score import TRENDS, Objective, RigCell, RigStat, find_point
from colcos_experiments.errors import SweepError
from colcos_experiments.experiments import PAPER_EXPERIMENTS, Point, custom_points, paper_points
from colcos_experiments.stats import PointKey
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.world import WorldConfig

KEYS = ("name", "config", "base", "experiments", "grid_spec", "params", "enqueue",
        "candidates", "trials_per_point", "seed", "trial_seed", "sampler", "constraints",
        "objectives", "finalists")
KINDS = ("float", "int", "categorical")
SAMPLERS = ("tpe", "random")
RIG_VALUES: dict[str, RigStat] = {"success_rate": "success_rate", "t_f_mean_s": "mean",
                                  "t_f_median_s": "median"}


@dataclass(frozen=True)
class Param:
    """One open parameter: a world key and its range (Optuna's float, int or categorical)."""

    key: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    step: float | None = None
    choices: tuple[Any, ...] = ()


@dataclass(frozen=True)
class Finalists:
    """How many of the best candidates are re-run, with how many trials, at which seed."""

    count: int
    trials_per_point: int
    trial_seed: int


@dataclass(frozen=True)
class Spec:
    """A calibration study: every key of the YAML, checked."""

    name: str
    base: WorldConfig
    experiments: tuple[str, ...]
    grid_spec: Path | None
    params: tuple[Param, ...]
    enqueue: tuple[dict[str, Any], ...]
    candidates: int
    trials_per_point: int
    seed: int
    trial_seed: int
    sampler: str
    startup_candidates: int
    constraints: dict[str, float]
    objectives: tuple[Objective, ...]
    finalists: Finalists

    def world(self, params: dict[str, Any]) -> WorldConfig:
        """The candidate's world: the base with ``params`` set, in whichever order passes
        the checks across keys (a minimum raised above the base's maximum is set after
        that maximum)."""
        return _with(self.base, params, f"candidate {params}")

    def points(self, world: WorldConfig) -> list[Point]:
        """The points every candidate is scored on, built on ``world``."""
        points = [p for name in self.experiments for p in paper_points(name, world)]
        if self.grid_spec is not None:
            points += custom_points(self.grid_spec, world)
        return points


def _with(base: WorldConfig, params: dict[str, Any], where: str) -> WorldConfig:
    """``base`` with every key of ``params`` set, one at a time, each pass setting those the
    world accepts until all are set; SweepError when a pass sets none."""
    config, left = base, dict(params)
    while left:
        tried = len(left)
        refused: dict[str, Exception] = {}
        for key, value in list(left.items()):
            try:
                config = world_config.with_overrides(config, {key: value})
                del left[key]
            except (ConfigError, ValueError) as err:
                refused[key] = err
        if len(refused) == tried:
            key = next(iter(refused))
            raise SweepError(f"{where}: {refused[key]}") from refused[key]
    return config


def _fail(where: str, value: Any, expected: str) -> SweepError:
    return SweepError(f"calibration spec {where} = {value!r}: expected {expected}")


def _int(data: dict[str, Any], key: str, where: str, default: int | None, lo: int) -> int:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise _fail(f"{where}{key}", value, f"an integer >= {lo}")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, value, "a finite number")
    return float(value)


def _mapping(value: Any, where: str, keys: tuple[str, ...] | None = None) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _fail(where, value, "a mapping")
    unknown = sorted(set(map(str, value)) - set(keys)) if keys is not None else []
    if unknown:
        raise SweepError(f"calibration spec key {where}.{unknown[0]} is unknown; valid keys: "
                         f"{', '.join(keys or ())}")
    return value


def _param(key: str, data: Any) -> Param:
    where = f"params.{key}"
    data = _mapping(data, where, ("type", "low", "high", "log", "step", "choices"))
    kind = data.get("type")
    if kind not in KINDS:
        raise _fail(f"{where}.type", kind, f"one of {', '.join(KINDS)}")
    if kind == "categorical":
        choices = data.get("choices")
        if not isinstance(choices, list) or not choices or any(
                not isinstance(c, (bool, int, float, str)) for c in choices):
            raise _fail(f"{where}.choices", choices, "a non-empty list of numbers, strings "
                        "or booleans")
        param = Param(key, kind, choices=tuple(choices))
    else:
        low, high = (_number(data.get(k), f"{where}.{k}") for k in ("low", "high"))
        if kind == "int" and not all(float(v).is_integer() for v in (low, high)):
            raise _fail(f"{where}.low/high", [low, high], "integers for type int")
        if not low < high:
            raise _fail(f"{where}.high", high, f"> low ({low})")
        log = data.get("log", False)
        if not isinstance(log, bool) or (log and low <= 0):
            raise _fail(f"{where}.log", log, "true or false (true needs low > 0)")
        step = data.get("step")
        if step is not None and (_number(step, f"{where}.step") <= 0 or log):
            raise _fail(f"{where}.step", step, "a number > 0, and no step with log: true")
        param = Param(key, kind, low, high, log, None if step is None else float(step))
    return param


def _ends(value: Param, high: bool) -> Any:
    if value.kind == "categorical":
        return value.choices[-1 if high else 0]
    end = value.high if high else value.low
    return int(end) if value.kind == "int" else end


def _objective(item: Any, i: int, points: list[Point], root: Path) -> Objective:
    where = f"objectives[{i}]"
    data = _mapping(item, where, ("kind", "experiment", "params", "table", "success_scale",
                                  "t_f_scale_s"))
    kind = data.get("kind")
    if kind == "median_t_f":
        experiment = data.get("experiment", "swarm-size")
        params = _mapping(data.get("params", {"robots": 6}), f"{where}.params")
        keys: list[PointKey] = [{"experiment": p.experiment, "params": p.params} for p in points]
        if find_point(keys, experiment, params) is None:
            raise _fail(where, {"experiment": experiment, "params": params}, "a point of "
                        "the study: " + "; ".join(f"{p.experiment} {p.label}" for p in points))
        return Objective("median_t_f", experiment, dict(params))
    if kind == "rig_distance":
        table = data.get("table")
        if not isinstance(table, str):
            raise _fail(f"{where}.table", table, "the path of a CSV of rig trials")
        scales = {k: _number(data.get(k, d), f"{where}.{k}")
                  for k, d in (("success_scale", 0.1), ("t_f_scale_s", 60.0))}
        if min(scales.values()) <= 0:
            raise _fail(f"{where}.scales", scales, "numbers > 0")
        return Objective("rig_distance", rig=_rig_table(root / table, points),
                         success_scale=scales["success_scale"],
                         t_f_scale_s=scales["t_f_scale_s"])
    raise _fail(f"{where}.kind", kind, "median_t_f or rig_distance")


def _rig_table(path: Path, points: list[Point]) -> tuple[RigCell, ...]:
    """The measured table: a row per point (``experiment`` and the point's parameter
    columns, as trials.csv names them) with ``success_rate``, ``t_f_mean_s`` and/or
    ``t_f_median_s`` (an empty cell is not compared)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(csv.DictReader(f))
    except OSError as err:
        raise SweepError(f"calibration spec rig table {str(path)!r} cannot be read: {err}"
                         ) from err
    cells = []
    for n, line in enumerate(lines, start=2):
        point = next((p for p in points if line.get("experiment") == p.experiment and all(
            line.get(k) == str(v) for k, v in p.params.items())), None)
        if point is None:
            raise SweepError(f"rig table {str(path)!r} line {n}: {dict(line)!r} names no "
                             "point of the study; expected one of: " + "; ".join(
                                 f"{p.experiment} {p.label}" for p in points))
        for column, stat in RIG_VALUES.items():
            if line.get(column):
                cells.append(RigCell(point.experiment, dict(point.params), stat,
                                     _number(_float(line[column]), f"{path.name} line {n} "
                                             f"{column}")))
    if not cells:
        raise SweepError(f"rig table {str(path)!r}: no measured value; expected columns "
                         f"{', '.join(RIG_VALUES)}")
    return tuple(cells)


def _float(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def load(path: Path, overrides: dict[str, Any] | None = None) -> Spec:
    """Read and check a calibration spec (relative paths in it are taken from its folder);
    ``overrides`` replace top-level keys (the command line's ``--seed`` ...)."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise SweepError(f"calibration spec {str(path)!r} cannot be read: {err}") from err
    data = {**_mapping(data, "(top level)", KEYS), **(overrides or {})}
    root = path.resolve().parent
    try:
        base = world_config.load(root / data["config"] if data.get("config") else None,
                                 _mapping(data.get("base"), "base"))
    except ConfigError as err:
        raise SweepError(f"calibration spec base: {err}") from err
    experiments = data.get("experiments", list(PAPER_EXPERIMENTS))
    if experiments == "paper":
        experiments = list(PAPER_EXPERIMENTS)
    if not isinstance(experiments, list) or any(e not in PAPER_EXPERIMENTS for e in experiments):
        raise _fail("experiments", experiments, f"'paper' or a list of "
                    f"{', '.join(PAPER_EXPERIMENTS)}")
    grid = data.get("grid_spec")
    params = _mapping(data.get("params"), "params")
    if not params:
        raise _fail("params", data.get("params"), "a mapping of world keys to ranges")
    spec_params = tuple(_param(str(k), v) for k, v in params.items())
    for high in (False, True):  # every open key at its low (high) end: keys and ranges
        ends = {p.key: _ends(p, high) for p in spec_params}
        try:
            _with(base, ends, "")
        except SweepError as err:
            key = next((k for k in ends if k in str(err)), None)
            raise _fail(f"params.{key}" if key else "params", "high" if high else "low",
                        f"ranges whose ends the world accepts, all at once "
                        f"({str(err).removeprefix(': ')})") from err
    seed = _int(data, "seed", "", 1, 0)
    sampler = _mapping(data.get("sampler"), "sampler", ("kind", "startup_candidates"))
    if sampler.get("kind", "tpe") not in SAMPLERS:
        raise _fail("sampler.kind", sampler.get("kind"), f"one of {', '.join(SAMPLERS)}")
    trials = _int(data, "trials_per_point", "", None, 1)
    finalists = _mapping(data.get("finalists"), "finalists",
                         ("count", "trials_per_point", "trial_seed"))
    constraints = _mapping(data.get("constraints"), "constraints", tuple(TRENDS))
    spec = Spec(
        name=str(data.get("name", "calibration")), base=base,
        experiments=tuple(experiments),
        grid_spec=None if grid is None else root / str(grid), params=spec_params,
        enqueue=tuple(_mapping(e, f"enqueue[{i}]")
                      for i, e in enumerate(data.get("enqueue") or [])),
        candidates=_int(data, "candidates", "", None, 1), trials_per_point=trials, seed=seed,
        trial_seed=_int(data, "trial_seed", "", seed, 0),
        sampler=str(sampler.get("kind", "tpe")),
        startup_candidates=_int(sampler, "startup_candidates", "sampler.", 10, 1),
        constraints={k: _number(v, f"constraints.{k}") for k, v in constraints.items()},
        objectives=(), finalists=Finalists(
            _int(finalists, "count", "finalists.", 0, 0),
            _int(finalists, "trials_per_point", "finalists.", 100, 1),
            _int(finalists, "trial_seed", "finalists.", seed + 1, 0)))
    return _checked(spec, data.get("objectives"), root)


def _checked(spec: Spec, objectives: Any, root: Path) -> Spec:
    """The spec with its objectives, once its points, constraints and enqueued candidates
    are known to fit together."""
    try:
        points = spec.points(spec.base)
    except SweepError as err:
        raise SweepError(f"calibration spec points: {err}") from err
    present = {p.experiment for p in points}
    for name in spec.constraints:
        if TRENDS[name].experiment not in present:
            raise _fail(f"constraints.{name}", spec.constraints[name],
                        f"experiments to include {TRENDS[name].experiment!r}")
    if not isinstance(objectives, list) or not objectives:
        raise _fail("objectives", objectives, "a non-empty list (kind: median_t_f or "
                    "rig_distance)")
    keys = {p.key for p in spec.params}
    for i, item in enumerate(spec.enqueue):
        if set(item) != keys:
            raise _fail(f"enqueue[{i}]", item, f"a value for each of {', '.join(sorted(keys))}")
        for param in spec.params:
            value = item[param.key]
            if not (value in param.choices if param.kind == "categorical" else
                    isinstance(value, (int, float)) and param.low <= value <= param.high):
                raise _fail(f"enqueue[{i}].{param.key}", value, "a value in params."
                            f"{param.key}'s range")
    return dataclasses.replace(spec, objectives=tuple(
        _objective(item, i, points, root) for i, item in enumerate(objectives)))
