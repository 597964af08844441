"""The paper's trends and the calibration objectives, measured on a sweep's point summaries.

A summary is one entry of ``summary.json``'s ``points`` (``experiment``, ``params`` and
:func:`colcos_experiments.stats.summarise`'s keys). Every trend is a number; a constraint
holds when ``value <= 0`` (Optuna's convention), with a trend that cannot be measured (a
point missing, no finishing time to compare) counted as a violation of :data:`UNMEASURED`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np

from colcos_experiments.stats import PointKey, PointSummary

UNMEASURED = 1.0  # the violation of a trend that cannot be measured
RigStat = Literal["success_rate", "mean", "median"]  # S_r, or T_f's mean or median (s)
P = TypeVar("P", bound=PointKey)


def find_point(summaries: Sequence[P], experiment: str, params: dict[str, Any]) -> P | None:
    """The summary of ``experiment`` whose params include ``params`` (numbers compared to
    1e-9), or None."""
    def same(a: Any, b: Any) -> bool:
        if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) \
                or not isinstance(b, (int, float)):
            return bool(a == b) and type(a) is type(b)
        return math.isclose(a, b, rel_tol=1e-9)
    return next((s for s in summaries if s["experiment"] == experiment and all(
        k in s["params"] and same(s["params"][k], v) for k, v in params.items())), None)


def _success(summaries: Sequence[PointSummary], experiment: str, **params: Any) -> float | None:
    point = find_point(summaries, experiment, params)
    return None if point is None else float(point["success_rate"])


def _series(summaries: Sequence[PointSummary], experiment: str, key: str
            ) -> list[tuple[float, float, float | None]]:
    """(x, S_r, mean T_f) of the experiment's points, by ``params[key]``."""
    return sorted((float(s["params"][key]), float(s["success_rate"]), s["t_f"]["mean"])
                  for s in summaries if s["experiment"] == experiment and key in s["params"])


def sharp_drop(series: Sequence[tuple[float, float, float | None]], at: float) -> float | None:
    """How much more S_r falls from ``at`` to the next point than in any step before it:
    ``(S_r(at) - S_r(next)) - max(0, largest earlier step's fall)`` ("falls slowly, then
    sharply beyond ``at``"); None without a point at ``at`` and one after it."""
    xs = [x for x, _, _ in series]
    i = next((j for j, x in enumerate(xs) if math.isclose(x, at, rel_tol=1e-9)), None)
    if i is None or i + 1 >= len(series):
        return None
    s_r = [s for _, s, _ in series]
    before = max((s_r[j] - s_r[j + 1] for j in range(i)), default=0.0)
    return (s_r[i] - s_r[i + 1]) - max(0.0, before)


def relative_rise(series: Sequence[tuple[float, float, float | None]]) -> float | None:
    """Mean T_f's least-squares slope times the range of x, over the mean T_f: the fitted
    rise across the range as a fraction (0.5: +50 %); over the points with a T_f, None when
    fewer than two x values have one."""
    have = [(x, t) for x, _, t in series if t is not None]
    if len({x for x, _ in have}) < 2:
        return None
    x = np.array([p[0] for p in have])
    t = np.array([p[1] for p in have])
    slope = float(np.polyfit(x, t, 1)[0])
    return slope * float(x.max() - x.min()) / float(t.mean())


@dataclass(frozen=True)
class Trend:
    """A paper trend: what it measures, on which experiment, and its constraint's sense."""

    measure: str
    experiment: str
    sense: str  # "max": the measure must be <= the threshold; "min": >=
    meaning: str
    of: Callable[[Sequence[PointSummary]], float | None] = field(repr=False, compare=False)

    def violation(self, summaries: Sequence[PointSummary], threshold: float) -> float:
        value = self.of(summaries)
        if value is None:
            return UNMEASURED
        return value - threshold if self.sense == "max" else threshold - value


_TREND_LIST = (
    Trend("single_pheromone", "ablation", "max", "S_r with the attractive pheromone only "
          "(Fig. 9)", lambda s: _success(s, "ablation", repellent=False)),
    Trend("both_pheromones", "ablation", "min", "S_r with both pheromones, N = 6 (Fig. 9)",
          lambda s: _success(s, "ablation", repellent=True)),
    Trend("n_drop", "swarm-size", "min", "S_r's fall beyond N = 10 less the largest fall "
          "before (Fig. 10a)", lambda s: sharp_drop(_series(s, "swarm-size", "robots"), 10)),
    Trend("sigma_drop", "diffusion", "min", "S_r's fall beyond sigma_A = 7 cm less the "
          "largest fall before (Fig. 10c)",
          lambda s: sharp_drop(_series(s, "diffusion", "sigma_a_m"), 0.07)),
    Trend("t_f_rise_n", "swarm-size", "min", "mean T_f's fitted relative rise from the "
          "smallest to the largest N (Fig. 10b: rises)",
          lambda s: relative_rise(_series(s, "swarm-size", "robots"))),
    Trend("t_f_rise_sigma", "diffusion", "max", "mean T_f's fitted relative rise across "
          "sigma_A (Fig. 10d: falls)",
          lambda s: relative_rise(_series(s, "diffusion", "sigma_a_m"))),
)
# The constraint keys of a spec: the measure and its sense (``n_drop_min: 0.2``).
TRENDS = {f"{t.measure}_{t.sense}": t for t in _TREND_LIST}


def measures(summaries: Sequence[PointSummary]) -> dict[str, float | None]:
    """Every trend's measure (None where it cannot be measured)."""
    return {t.measure: t.of(summaries) for t in _TREND_LIST}


@dataclass(frozen=True)
class Scored:
    """One candidate's sweep: point summaries, trend measures, constraints, objectives."""

    summaries: list[PointSummary]
    measures: dict[str, float | None]
    violations: list[float]  # Optuna's constraint values (<= 0: the trend holds)
    objectives: list[float]


@dataclass(frozen=True)
class Finalist:
    """A candidate re-run at the finalists' trials and seed, and its score there."""

    candidate: int  # the study's trial number
    params: dict[str, Any]
    scored: Scored


def violations(summaries: Sequence[PointSummary], thresholds: dict[str, float]) -> list[float]:
    """Optuna's constraint values, in the order of ``thresholds`` (<= 0: the trend holds)."""
    return [TRENDS[key].violation(summaries, value) for key, value in thresholds.items()]


@dataclass(frozen=True)
class RigCell:
    """One measured value of the rig table: a point's S_r or mean/median T_f."""

    experiment: str
    params: dict[str, Any]
    stat: RigStat
    value: float


@dataclass(frozen=True)
class Objective:
    """A value to minimise: the median T_f at one point, or the distance to a rig table."""

    kind: str  # "median_t_f" or "rig_distance"
    experiment: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    rig: tuple[RigCell, ...] = ()
    success_scale: float = 0.1
    t_f_scale_s: float = 60.0

    @property
    def label(self) -> str:
        if self.kind == "median_t_f":
            where = ", ".join(f"{k}={v}" for k, v in self.params.items())
            return f"median T_f ({self.experiment} {where}), s"
        return f"distance to the rig table ({len(self.rig)} values)"

    def value(self, summaries: Sequence[PointSummary], t_out_s: float) -> float:
        """The objective; a missing T_f (no successful trial) counts as ``t_out_s``."""
        if self.kind == "median_t_f":
            point = find_point(summaries, self.experiment, self.params)
            if point is None:
                raise KeyError(f"no point {self.experiment} {self.params} in the summaries")
            median = point["t_f"]["median"]
            return float(t_out_s if median is None else median)
        terms = []
        for cell in self.rig:
            point = find_point(summaries, cell.experiment, cell.params)
            if point is None:
                raise KeyError(f"no point {cell.experiment} {cell.params} in the summaries")
            if cell.stat == "success_rate":
                terms.append((point["success_rate"] - cell.value) / self.success_scale)
            else:
                sim = point["t_f"][cell.stat]
                terms.append(((t_out_s if sim is None else sim) - cell.value)
                             / self.t_f_scale_s)
        return math.sqrt(sum(t * t for t in terms) / len(terms))
