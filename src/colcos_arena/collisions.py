"""Non-penetrating contacts: robots never overlap each other or leave the arena."""

from __future__ import annotations

import numpy as np

from colcos_arena import neighbours

_SLACK = 1e-10  # each robot of a pushed pair moves this much beyond touching


def clamp_to_arena(xy: np.ndarray, radius: float, width: float, height: float) -> np.ndarray:
    """Positions ``[..., 2]`` moved inside the walls by the robot radius."""
    inside = np.empty(np.shape(xy))
    np.minimum(np.maximum(xy[..., 0], radius), width - radius, out=inside[..., 0])
    np.minimum(np.maximum(xy[..., 1], radius), height - radius, out=inside[..., 1])
    return inside


def overlaps(xy: np.ndarray, radius: float) -> np.ndarray:
    """``[..., N]`` True where a robot's disc overlaps another's (``xy``: ``[..., N, 2]``)."""
    lead, n = xy.shape[:-2], xy.shape[-2]
    xy = xy.reshape(-1, n, 2)
    batch = xy.shape[0]
    pairs = neighbours.within(xy, xy, 2.0 * radius, skip_self=True)
    hit = pairs.masked(np.sqrt(pairs.d2) < 2.0 * radius - 1e-9, False)
    return np.bincount(pairs.item, weights=hit, minlength=batch * n).reshape(lead + (n,)) > 0


def resolve(previous: np.ndarray, proposed: np.ndarray, radius: float, width: float,
            height: float, iterations: int = 100,
            fixed: np.ndarray | None = None) -> np.ndarray:
    """Positions ``[..., N, 2]`` after contacts, given the previous non-overlapping ones.

    Each overlapping pair is pushed apart along its centre line, half the overlap each
    (equal masses), then clamped to the walls, a few times over. A ``fixed`` robot
    (``[..., N]``, e.g. one standing still with its wheels braked) is not pushed: the other
    robot of the pair takes the whole overlap. A trial whose overlaps are not all gone
    after ``iterations`` passes keeps its previous positions (which did not overlap), so the
    invariant holds whatever happens.

    Only pairs within ``2 radius + margin`` of each other are examined; the list is rebuilt
    whenever a robot has moved more than ``margin / 2`` since, so no contact is missed and
    each robot's pushes are summed in index order as over all pairs.
    """
    lead, n = proposed.shape[:-2], proposed.shape[-2]
    xy = clamp_to_arena(proposed, radius, width, height).reshape(-1, n, 2)
    previous = previous.reshape(xy.shape)
    batch = xy.shape[0]
    if fixed is None:
        fixed = np.zeros(lead + (n,), dtype=bool)
    fixed = np.broadcast_to(fixed, lead + (n,)).reshape(-1)
    margin = 2.0 * radius
    pairs, built, share = None, xy, None
    for _ in range(iterations):
        if pairs is None or np.max(np.abs(xy - built)) > margin / 2.0:
            pairs = neighbours.within(xy, xy, 2.0 * radius + margin, skip_self=True).compact()
            built, share = xy, None
            i, j = pairs.item, pairs.other
            dx, dy, d2 = pairs.dx, pairs.dy, pairs.d2  # the same differences as below
        else:
            flat = xy.reshape(-1, 2)
            x, y = flat[:, 0], flat[:, 1]
            dx, dy = x.take(i) - x.take(j), y.take(i) - y.take(j)
            d2 = dx * dx + dy * dy
        dist = np.sqrt(d2)
        overlap = 2.0 * radius - dist
        hit = overlap > 0.0
        if not hit.any():
            return xy.reshape(lead + (n, 2))
        if share is None:
            free_i = ~fixed[i]
            # Share of the overlap robot i takes in pair (i, j): 1/2, all of it or none.
            share = np.where(free_i & fixed[j], 1.0, np.where(free_i, 0.5, 0.0))
            # Coincident centres: push along x, lower index to the left (deterministic).
            order = np.sign((j % n) - (i % n)).astype(np.float64)
        coincident = dist < 1e-15
        safe = np.where(coincident, 1.0, dist)
        ux = np.where(coincident, -order, dx / safe)
        uy = np.where(coincident, 0.0, dy / safe)
        push = np.where(hit, share * (overlap + 2.0 * _SLACK), 0.0)
        moved = np.stack([neighbours.sum_over(pairs, push * ux, batch * n),
                          neighbours.sum_over(pairs, push * uy, batch * n)], axis=-1)
        xy = clamp_to_arena(xy + moved.reshape(batch, n, 2), radius, width, height)
    stuck = np.asarray(overlaps(xy, radius).any(axis=-1))  # [B]
    return np.where(stuck[:, None, None], previous, xy).reshape(lead + (n, 2))
