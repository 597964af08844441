"""The referee: which goal each finished robot holds, and whether the deployment succeeded.

Success (paper III): every goal ends with exactly one robot stopped on it (centre within the
tolerance) that has released repellent (in the single-pheromone ablation: that has stopped),
before T_out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_interfaces_py.names import robot_name


def assign_goals(xy: NDArray[np.float64], done: NDArray[np.bool_], goals: NDArray[np.float64],
                 tolerance: float) -> NDArray[np.intp]:
    """Index of the goal each done robot stands on (nearest, within tolerance), else -1.

    Args:
        xy: ``[B, N, 2]`` robot positions. done: ``[B, N]``. goals: ``[B, G, 2]``.
    """
    d = np.linalg.norm(xy[..., :, None, :] - goals[..., None, :, :], axis=-1)  # [B, N, G]
    nearest = np.argmin(d, axis=-1)
    close = np.take_along_axis(d, nearest[..., None], axis=-1)[..., 0] <= tolerance
    return np.where(done & close, nearest, -1)


def occupancy(assigned: NDArray[np.intp], goal_count: int) -> NDArray[np.intp]:
    """``[B, G]`` number of done robots on each goal."""
    hits = assigned[..., None] == np.arange(goal_count)
    counts: NDArray[np.intp] = hits.sum(axis=-2)
    return counts


def deployed(assigned: NDArray[np.intp], goal_count: int) -> NDArray[np.bool_]:
    """``[B]`` True where every goal holds exactly one done robot."""
    every: NDArray[np.bool_] = (occupancy(assigned, goal_count) == 1).all(axis=-1)
    return every


@dataclass(frozen=True)
class Verdict:
    """The referee's account of one trial."""

    success: bool
    reason: str
    occupants: tuple[tuple[int, ...], ...]  # per goal, 0-based robot indices
    failure: str = ""  # one word for tables: time-out, crowded, off-goal, unresponsive, empty


def verdict(assigned: np.ndarray, done: np.ndarray, responsive: np.ndarray, goal_count: int,
            timed_out: bool, done_word: str) -> Verdict:
    """Success and a one-line reason for one trial (``assigned``, ``done``: ``[N]``)."""
    occupants = tuple(tuple(int(i) for i in np.flatnonzero(assigned == g))
                      for g in range(goal_count))
    crowded = [g for g, occ in enumerate(occupants) if len(occ) > 1]
    empty = [g for g, occ in enumerate(occupants) if not occ]
    if not crowded and not empty and not timed_out:
        return Verdict(True, f"every goal holds exactly one {done_word} robot", occupants)
    off = np.flatnonzero(done & (assigned < 0))
    lost = np.flatnonzero(~responsive)
    failure = ("unresponsive" if lost.size else "crowded" if crowded else "time-out"
               if timed_out else "off-goal" if off.size else "empty")
    parts = []
    if lost.size:
        parts.append("unresponsive: " + ", ".join(robot_name(int(i) + 1) for i in lost))
    for g in crowded:
        who = ", ".join(robot_name(i + 1) for i in occupants[g])
        parts.append(f"goal {g} holds {len(occupants[g])} robots ({who})")
    if empty:
        parts.append("no robot on goal " + ", ".join(str(g) for g in empty))
    if off.size:
        parts.append(f"{done_word} off every goal: "
                     + ", ".join(robot_name(int(i) + 1) for i in off))
    if timed_out:
        pending = np.flatnonzero(~done & responsive)
        waiting = ", ".join(robot_name(int(i) + 1) for i in pending)
        parts.insert(0, "time-out" + (f" with {waiting} not {done_word}" if pending.size else ""))
    return Verdict(False, "; ".join(parts), occupants, failure)
