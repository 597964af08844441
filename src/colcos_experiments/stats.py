"""Summary statistics of trials: success rate with a Wilson interval, finishing times, and a
rank-sum test of two sets of finishing times."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypedDict

import numpy as np

Z_95 = 1.959963984540054


def wilson(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); exactly 0 below
    no success and exactly 1 above all successes (the formula's rounding would leave
    a few 1e-18 there)."""
    if trials <= 0:
        raise ValueError(f"trials {trials!r} must be > 0")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes {successes!r} must be within 0..{trials}")
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return lo, hi


class Trial(Protocol):
    """What a summary reads of a trial (a sweep's ``TrialRow``)."""

    @property
    def success(self) -> bool: ...
    @property
    def finishing_time_s(self) -> float | None: ...
    @property
    def failure(self) -> str: ...


class Times(TypedDict):
    """Finishing times of the successful trials (:func:`finishing_times`); null without."""

    n: int
    mean: float | None
    median: float | None
    std: float | None  # the sample's; null below 2 trials
    below_mean: float | None  # the fraction of times below the mean


class Summary(TypedDict):
    """A set of trials (:func:`summarise`)."""

    trials: int
    successes: int
    success_rate: float
    wilson_95: list[float]  # [low, high]
    t_f: Times
    failures: dict[str, int]  # failed trials by the referee's word, the words sorted


class PointKey(TypedDict):
    """Which sweep point: its experiment and parameters (as ``Point``'s)."""

    experiment: str
    params: dict[str, Any]


class PointSummary(PointKey, Summary):
    """The summary of a sweep point, an entry of summary.json's ``points``."""


def finishing_times(times: Sequence[float | None]) -> Times:
    """Mean, median, sample std (null below 2 trials) and count of T_f values."""
    values = np.asarray([t for t in times if t is not None], dtype=np.float64)
    if values.size == 0:
        return {"n": 0, "mean": None, "median": None, "std": None, "below_mean": None}
    mean = float(values.mean())
    return {"n": int(values.size), "mean": mean, "median": float(np.median(values)),
            "std": float(values.std(ddof=1)) if values.size > 1 else None,
            "below_mean": float((values < mean).mean())}


def summarise(rows: Sequence[Trial]) -> Summary:
    """Summary of one point's trial rows."""
    n = len(rows)
    k = sum(1 for r in rows if r.success)
    lo, hi = wilson(k, n)
    failures: dict[str, int] = {}
    for r in rows:
        if not r.success:
            failures[r.failure] = failures.get(r.failure, 0) + 1
    return {"trials": n, "successes": k, "success_rate": k / n, "wilson_95": [lo, hi],
            "t_f": finishing_times([r.finishing_time_s for r in rows if r.success]),
            "failures": dict(sorted(failures.items()))}


@dataclass(frozen=True)
class RankSum:
    """A rank-sum test of ``a`` against ``b`` (:func:`rank_sum`)."""

    u: float  # pairs (a_i, b_j) with a_i > b_j, ties counting a half
    z: float  # (u - its mean) / its standard error, continuity-corrected; < 0: a sooner
    p: float  # two-sided
    a_below: float  # the chance that a trial of a finishes before one of b, ties a half


def rank_sum(a: Sequence[float], b: Sequence[float]) -> RankSum:
    """Mann-Whitney rank-sum test of finishing times ``a`` against ``b``: two-sided p by the
    normal approximation with the tie correction and a continuity correction of 1/2.

    A failed trial counts as ``math.inf`` (censored at a common T_out: it ties with every
    other failure and ranks above every success), so a rank test needs no model of the
    censoring. ``a_below`` 0.5: neither side is faster. Each side needs a value.
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.size == 0 or y.size == 0:
        raise ValueError(f"rank_sum needs values on both sides, got {x.size} and {y.size}")
    if np.isnan(x).any() or np.isnan(y).any():
        raise ValueError("rank_sum: NaN among the values (a failure is math.inf)")
    _, inverse, counts = np.unique(np.concatenate([x, y]), return_inverse=True,
                                   return_counts=True)
    ranks = (np.cumsum(counts) - (counts - 1) / 2.0)[inverse]  # average ranks, from 1
    n1, n2 = x.size, y.size
    n = n1 + n2
    u = float(ranks[:n1].sum() - n1 * (n1 + 1) / 2.0)
    a_below = 1.0 - u / (n1 * n2)
    mean = n1 * n2 / 2.0
    ties = float(np.sum(counts.astype(np.float64) ** 3 - counts))
    var = n1 * n2 / 12.0 * ((n + 1) - ties / (n * (n - 1)))
    if var <= 0.0:  # every value equal
        return RankSum(u, 0.0, 1.0, a_below)
    shift = u - mean
    corrected = math.copysign(max(abs(shift) - 0.5, 0.0), shift)
    z = corrected / math.sqrt(var)
    return RankSum(u, z, _two_sided_p(z), a_below)


def mid_rank(value: float, sample: Sequence[float]) -> float:
    """Where ``value`` falls in ``sample``: the fraction below it, ties counting a half (0
    below every value, 1 above every value; ``math.inf`` for a failure ties with failures)."""
    s = np.asarray(sample, dtype=np.float64)
    if s.size == 0:
        raise ValueError("mid_rank needs a sample, got none")
    if math.isnan(value) or np.isnan(s).any():
        raise ValueError("mid_rank: NaN among the values (a failure is math.inf)")
    return float(((s < value).sum() + 0.5 * (s == value).sum()) / s.size)


@dataclass(frozen=True)
class UniformMean:
    """Whether mid-ranks look like draws of the samples they were ranked in
    (:func:`uniform_mean`)."""

    n: int
    mean: float  # 0.5 if they are
    z: float  # (mean - 0.5) / sqrt(1 / (12 n)); < 0: the values lie low in their samples
    p: float  # two-sided


def uniform_mean(ranks: Sequence[float]) -> UniformMean:
    """The mean of ``n`` mid-ranks against that of ``n`` uniform draws (mean 1/2, variance
    1/12 each), by the normal approximation: a value drawn like its sample has a mid-rank
    uniform in [0, 1]."""
    r = np.asarray(ranks, dtype=np.float64)
    if r.size == 0:
        raise ValueError("uniform_mean needs ranks, got none")
    if ((r < 0.0) | (r > 1.0)).any() or np.isnan(r).any():
        raise ValueError(f"uniform_mean: ranks must lie in [0, 1], got {r.tolist()}")
    mean = float(r.mean())
    z = (mean - 0.5) / math.sqrt(1.0 / (12.0 * r.size))
    return UniformMean(int(r.size), mean, z, _two_sided_p(z))


def _two_sided_p(z: float) -> float:
    """P(|Z| >= |z|) for a standard normal Z."""
    return math.erfc(abs(z) / math.sqrt(2.0))
