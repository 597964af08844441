"""Exact neighbour search: every (item, other) pair of a batch closer than a reach.

Field sums, proximity beams, contacts and goal assignment only involve pairs closer than
some reach (a pheromone's cut-off radius, the beam range, a contact margin, the goal
tolerance). ``within`` returns exactly those pairs, sorted by (item, other), from all
pairs for small batches or from a grid of square cells of side ``reach`` (only the 3 x 3
cells round an item can hold its neighbours) for large ones. Both ways give the same pairs
in the same order, so every sum over them is bit-identical whichever way was used.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CELLS_ABOVE = 4096  # candidate pairs per trial above which cells are used (or when fewer
# than half the others are active: the cell lists hold only active ones)


@dataclass(frozen=True)
class Pairs:
    """Pairs as flat indices: ``item`` into ``[B * P]``, ``other`` into ``[B * S]``.

    ``keep`` is None when every listed pair is within reach, else a mask of those that are
    (the all-pairs search lists every pair and masks, which is cheaper than compressing).
    """

    item: np.ndarray
    other: np.ndarray
    dx: np.ndarray  # item minus other, x (m)
    dy: np.ndarray
    d2: np.ndarray  # squared distance, dx * dx + dy * dy
    keep: np.ndarray | None = None

    def compact(self) -> Pairs:
        """The same pairs without the ones out of reach (``keep`` None)."""
        if self.keep is None:
            return self
        k = self.keep
        return Pairs(self.item[k], self.other[k], self.dx[k], self.dy[k], self.d2[k])

    def masked(self, values: np.ndarray, fill: float) -> np.ndarray:
        """``values`` per pair, with ``fill`` for pairs out of reach."""
        return values if self.keep is None else np.where(self.keep, values, fill)


@functools.lru_cache(maxsize=64)
def _all_pairs(batch: int, p: int, s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    b, i, j = np.meshgrid(np.arange(batch), np.arange(p), np.arange(s), indexing="ij")
    arrays = ((b * p + i).ravel(), (b * s + j).ravel(), (i == j).ravel())
    for a in arrays:
        a.setflags(write=False)
    return arrays


def _cell_pairs(items: np.ndarray, others: np.ndarray, reach: float, skip_self: bool,
                active: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Candidate pairs from the 3 x 3 cells round each item, sorted by (item, other).

    Every other is listed in the nine cells round its own, sorted by (cell, other index);
    an item's candidates are then the list of its own cell, so pairs come out in order.
    """
    batch, p = items.shape[:2]
    s = others.shape[1]
    both = np.concatenate([items.reshape(-1, 2), others.reshape(-1, 2)])
    x, y = both[:, 0], both[:, 1]  # min and max per coordinate (a 1-D reduction is fast)
    low = np.array([x.min(), y.min()])
    # Cells a little wider than the reach: rounding in (xy - low) / side can then never put
    # two points within reach of each other more than one cell apart.
    side = reach * (1.0 + 1e-6)
    span = np.floor((np.array([x.max(), y.max()]) - low) / side).astype(np.int64) + 3
    cells = batch * span[0] * span[1]

    def keys(xy: np.ndarray) -> NDArray[np.int64]:  # cell (cx, cy) of trial b, one cell of margin
        c = np.floor((xy - low) / side).astype(np.int64) + 1
        trial = np.arange(xy.shape[0])[:, None]
        key: NDArray[np.int64] = ((trial * span[0] + c[..., 0]) * span[1] + c[..., 1]).ravel()
        return key

    offsets = (np.arange(-1, 2)[:, None] * span[1] + np.arange(-1, 2)[None, :]).ravel()
    present = np.arange(batch * s) if active is None else np.flatnonzero(active)
    listed_in = (keys(others)[present][:, None] + offsets).ravel()  # [present * 9] cells
    listed = np.repeat(present, 9)
    # By cell, then by index: listed is in index order already, so a stable sort by cell.
    # (16-bit keys sort by radix, several times faster; the order is the same)
    order = np.argsort(listed_in.astype(np.uint16) if cells <= 1 << 16 else listed_in,
                       kind="stable")
    listed = listed[order]
    start = np.zeros(cells + 1, dtype=np.int64)
    np.cumsum(np.bincount(listed_in, minlength=cells), out=start[1:])
    cell = keys(items)
    count = start[cell + 1] - start[cell]
    total = int(count.sum())
    # Candidate k of item i is listed[start[cell_i] + (k - first candidate of i)].
    shift = start[cell] - (np.cumsum(count) - count)
    other = listed.take(np.repeat(shift, count) + np.arange(total))
    item = np.repeat(np.arange(batch * p), count)
    if skip_self:
        keep = (item % p) != (other % s)
        item, other = item[keep], other[keep]
    return item, other


def within(items: np.ndarray, others: np.ndarray, reach: float, skip_self: bool = False,
           other_active: np.ndarray | None = None) -> Pairs:
    """Pairs with squared distance ``<= reach ** 2``, sorted by (item, other).

    Args:
        items: ``[B, P, 2]`` positions. others: ``[B, S, 2]`` positions.
        reach: the largest distance kept (m), or ``inf`` for every pair.
        skip_self: drop pairs with the same index (items and others are the same robots).
        other_active: ``[B, S]`` which others exist; inactive ones are never paired.
    """
    items = np.asarray(items, dtype=np.float64)
    others = np.asarray(others, dtype=np.float64)
    batch, p = items.shape[:2]
    s = others.shape[1]
    if others.shape[0] != batch:
        raise ValueError(f"items {items.shape} and others {others.shape}: batch sizes differ")
    active = None if other_active is None else np.asarray(other_active, dtype=bool).ravel()
    sparse = active is not None and 2 * np.count_nonzero(active) < active.size
    if np.isfinite(reach) and batch * p * s > 0 and (p * s > CELLS_ABOVE or sparse):
        item, other = _cell_pairs(items, others, reach, skip_self, active)
        flat_items, flat_others = items.reshape(-1, 2), others.reshape(-1, 2)
        # take on one column is much faster than indexing [pairs, column] of a 2-D array.
        dx = flat_items[:, 0].take(item) - flat_others[:, 0].take(other)
        dy = flat_items[:, 1].take(item) - flat_others[:, 1].take(other)
        d2 = dx * dx + dy * dy
        near = np.flatnonzero(d2 <= reach * reach)
        return Pairs(item.take(near), other.take(near), dx.take(near), dy.take(near),
                     d2.take(near))
    item, other, same = _all_pairs(batch, p, s)
    dx = (items[:, :, None, 0] - others[:, None, :, 0]).ravel()
    dy = (items[:, :, None, 1] - others[:, None, :, 1]).ravel()
    d2 = dx * dx + dy * dy
    keep = d2 <= reach * reach
    if skip_self:
        keep &= ~same
    if active is not None:
        keep &= np.broadcast_to(active.reshape(batch, 1, s), (batch, p, s)).ravel()
    return Pairs(item, other, dx, dy, d2, keep)


def sum_over(pairs: Pairs, values: np.ndarray, size: int) -> np.ndarray:
    """``[size]``: per item, the sum of its pairs' values, added in order of ``other``.

    (``bincount`` adds in array order, so the result equals a loop over the others in
    index order that adds exact zeros for the others not paired.)
    """
    return np.bincount(pairs.item, weights=pairs.masked(values, 0.0), minlength=size)
