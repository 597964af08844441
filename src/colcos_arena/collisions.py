"""Non-penetrating contacts: robots never overlap each other or leave the arena."""

from __future__ import annotations

import numpy as np

_SLACK = 1e-10  # each robot of a pushed pair moves this much beyond touching


def clamp_to_arena(xy: np.ndarray, radius: float, width: float, height: float) -> np.ndarray:
    """Positions ``[..., 2]`` moved inside the walls by the robot radius."""
    return np.stack([np.clip(xy[..., 0], radius, width - radius),
                     np.clip(xy[..., 1], radius, height - radius)], axis=-1)


def overlaps(xy: np.ndarray, radius: float) -> np.ndarray:
    """``[..., N, N]`` True where two distinct robots' discs overlap."""
    d = np.linalg.norm(xy[..., :, None, :] - xy[..., None, :, :], axis=-1)
    n = xy.shape[-2]
    return (d < 2.0 * radius - 1e-9) & ~np.eye(n, dtype=bool)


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
    """
    xy = clamp_to_arena(proposed, radius, width, height)
    n = xy.shape[-2]
    if fixed is None:
        fixed = np.zeros(xy.shape[:-1], dtype=bool)
    free_i = ~fixed[..., :, None]
    # Share of the overlap robot i takes in pair (i, j): 1/2, all of it or none.
    share = np.where(free_i & fixed[..., None, :], 1.0, np.where(free_i, 0.5, 0.0))
    eye = np.eye(n, dtype=bool)
    # Coincident centres: push along x, lower index to the left (deterministic).
    order = np.sign(np.arange(n)[None, :] - np.arange(n)[:, None]).astype(np.float64)
    for _ in range(iterations):
        delta = xy[..., :, None, :] - xy[..., None, :, :]
        dist = np.linalg.norm(delta, axis=-1)
        overlap = np.where(eye, 0.0, 2.0 * radius - dist)
        hit = overlap > 0.0
        if not hit.any():
            return xy
        coincident = dist < 1e-15
        unit = np.where(coincident[..., None], np.stack([-order, np.zeros_like(order)], -1),
                        delta / np.where(coincident, 1.0, dist)[..., None])
        push = np.where(hit, share * (overlap + 2.0 * _SLACK), 0.0)[..., None] * unit
        xy = clamp_to_arena(xy + push.sum(axis=-2), radius, width, height)
    stuck = overlaps(xy, radius).any(axis=(-1, -2))
    return np.where(stuck[..., None, None], previous, xy)
