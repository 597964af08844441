"""The pheromone field: eq. 1 (bivariate normal scaled by K), eq. 2, and the sum of eq. 3.

Field values are in full-scale units: 1.0 is screen level 255 (the 0-255 normalisation of
eq. 8 is ``level = 255 * field``). Arrays carry any leading batch shape.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from colcos_arena import neighbours
from colcos_interfaces_py.world import PheromoneConfig

FEW_SOURCES = 16  # up to this many sources a trial, every point meets every source (no search)


def gaussian(dx: NDArray[np.float64], dy: NDArray[np.float64], spec: PheromoneConfig,
             squares: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
             ) -> NDArray[np.float64]:
    """Eq. 1 at offsets (dx, dy) from a source; with rho = 0 and sigma_x = sigma_y, eq. 2.

    With rho = 0 the two factors are evaluated separately, so that a grid of pixels can pass
    ``dx[1, W]`` and ``dy[H, 1]`` and get exactly the values of a point-wise call.
    ``squares``: ``(dx * dx, dy * dy)`` when the caller has them already.
    """
    sx, sy, rho = spec.sigma_x_m, spec.sigma_y_m, spec.rho
    norm = spec.k / (2.0 * math.pi * sx * sy * math.sqrt(1.0 - rho * rho))
    dx2, dy2 = (dx * dx, dy * dy) if squares is None else squares
    if rho == 0.0:  # exp(-dx^2 / (2 sx^2)), the sign moved to the divisor (the same value)
        return norm * np.exp(dx2 / -(2.0 * sx * sx)) * np.exp(dy2 / -(2.0 * sy * sy))
    q = dx2 / (sx * sx) + dy2 / (sy * sy) - 2.0 * rho * dx * dy / (sx * sy)
    return norm * np.exp(-q / (2.0 * (1.0 - rho * rho)))


def cutoff_m(spec: PheromoneConfig) -> float:
    """Cut-off radius (m): ``cutoff_sigmas`` standard deviations along the widest axis.

    Beyond it every point is at least ``cutoff_sigmas`` Mahalanobis units from the source,
    so a dropped term is below ``exp(-cutoff_sigmas^2 / 2)`` of the source's peak.
    """
    sx2, sy2 = spec.sigma_x_m ** 2, spec.sigma_y_m ** 2
    widest = 0.5 * (sx2 + sy2 + math.sqrt((sx2 - sy2) ** 2
                                          + 4.0 * (spec.rho * spec.sigma_x_m * spec.sigma_y_m) ** 2))
    return spec.cutoff_sigmas * math.sqrt(widest)


def in_reach(d2: np.ndarray, spec: PheromoneConfig) -> np.ndarray:
    """Whether squared distances ``d2`` are inside the cut-off (the one rule for it)."""
    reach = cutoff_m(spec)
    return d2 <= reach * reach


def field(points: np.ndarray, sources: np.ndarray, active: np.ndarray,
          spec: PheromoneConfig) -> np.ndarray:
    """Eq. 3: the sum over active sources of one type within the cut-off at each point.

    Args:
        points: ``[..., P, 2]`` positions (m).
        sources: ``[..., S, 2]`` source positions (m), leading shape broadcastable.
        active: ``[..., S]`` which sources exist (inactive ones add exactly 0).

    Returns:
        ``[..., P]`` field values. Sources are added one by one in index order, so the
        result does not depend on the batch size, on the order releases arrived in, or on
        whether the neighbour search used cells.
    """
    points = np.asarray(points, dtype=np.float64)
    sources = np.asarray(sources, dtype=np.float64)
    active = np.asarray(active, dtype=bool)
    if points.shape[-1] != 2 or sources.shape[-1] != 2:
        raise ValueError(f"points {points.shape} and sources {sources.shape} must end in 2")
    if active.shape != sources.shape[:-1]:
        raise ValueError(f"active {active.shape} must match sources {sources.shape[:-1]}")
    lead = np.broadcast_shapes(points.shape[:-2], sources.shape[:-2])
    p = points.shape[-2]
    if sources.shape[-2] <= FEW_SOURCES:
        return _sum_by_source(_flat(points, lead), _flat(sources, lead),
                              _flat(active[..., None], lead)[..., 0], spec).reshape(lead + (p,))
    if not active.all():  # sources inactive everywhere add nothing: leave them out
        used = np.flatnonzero(active.reshape(-1, active.shape[-1]).any(axis=0))
        sources, active = sources[..., used, :], active[..., used]
    s = sources.shape[-2]
    if s == 0:
        return np.zeros(lead + (p,))
    flat_points = _flat(points, lead)
    flat_sources = _flat(sources, lead)
    flat_active = _flat(active[..., None], lead)[..., 0]
    pairs = neighbours.within(flat_points, flat_sources, cutoff_m(spec),
                              other_active=flat_active)
    if pairs.keep is not None and 2 * np.count_nonzero(pairs.keep) < pairs.keep.size:
        pairs = pairs.compact()  # fewer than half the pairs count: evaluate only those
    total = neighbours.sum_over(pairs, gaussian(pairs.dx, pairs.dy, spec),
                                flat_points.shape[0] * p)
    return total.reshape(lead + (p,))


def _flat(a: np.ndarray, lead: tuple[int, ...]) -> np.ndarray:
    """``a[..., M, C]`` broadcast to the leading shape ``lead``, as ``[prod(lead), M, C]``."""
    if a.shape[:-2] != lead:
        a = np.broadcast_to(a, lead + a.shape[-2:])
    return a.reshape((-1,) + a.shape[-2:])


def _sum_by_source(points: np.ndarray, sources: np.ndarray, active: np.ndarray,
                   spec: PheromoneConfig) -> np.ndarray:
    """Eq. 3 for few sources (``[B, P, 2]``, ``[B, S, 2]``, ``[B, S]``), without a search.

    Every point meets every active source of its trial; the terms within the cut-off are
    added per point in source order, as the sum over neighbour pairs adds them.
    """
    batch, p = points.shape[:2]
    trial, source = np.nonzero(active)  # in (trial, source) order
    dx = points[..., 0].take(trial, axis=0)  # [active, P], then minus the source
    dx -= sources[trial, source, 0][:, None]
    dy = points[..., 1].take(trial, axis=0)
    dy -= sources[trial, source, 1][:, None]
    squares = dx * dx, dy * dy
    term = gaussian(dx, dy, spec, squares)
    term *= in_reach(squares[0] + squares[1], spec)  # terms beyond the cut-off: exactly 0
    item = (trial[:, None] * p + np.arange(p)).ravel()
    return np.bincount(item, weights=term.ravel(), minlength=batch * p).reshape(batch, p)


def levels(field_values: np.ndarray) -> np.ndarray:
    """Eq. 8's 0-255 normalisation, before the screen's saturation and quantisation."""
    return 255.0 * field_values


def screen_value(level: NDArray[np.float64]) -> NDArray[np.uint8]:
    """What one 8-bit screen channel shows for a level: saturated at 255, floored."""
    return np.floor(np.clip(level, 0.0, 255.0)).astype(np.uint8)
