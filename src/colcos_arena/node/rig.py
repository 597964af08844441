"""Rig mode's bookkeeping: each robot's latest tracked pose and when it arrived, the lost and
tracked-again changes to log, and the ``tracking`` block of result.json."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from colcos_arena import result
from colcos_interfaces_py import names


class TrackedPoses:
    """The latest tracked pose of each of ``n`` robots, and the wall time it arrived."""

    def __init__(self, n: int) -> None:
        self.poses = np.full((1, n, 3), np.nan)
        self.arrived = np.full(n, -np.inf)

    @staticmethod
    def problem(pose: Sequence[float], frame_id: str) -> str | None:
        """Why a tracked pose (x, y, heading) in ``frame_id`` is refused; None if it is not."""
        if frame_id != names.ARENA_FRAME or not np.isfinite(pose).all():
            return (f"tracked_pose {pose} in frame {frame_id!r}, expected finite values in "
                    f"{names.ARENA_FRAME!r}")
        return None

    def keep(self, i: int, pose: Sequence[float], now: float) -> None:
        """Robot i's pose arrived at wall time ``now``."""
        self.poses[0, i] = pose
        self.arrived[i] = now

    def have(self) -> np.ndarray:
        """``[N]``: whether each robot has had a tracked pose yet."""
        return np.asarray(np.isfinite(self.arrived))

    def ages(self, now: float) -> np.ndarray:
        """``[1, N]`` seconds since each robot's latest pose (inf: none yet)."""
        return (now - self.arrived)[None]


def lost_robots(robots: Sequence[str], pose_lost: np.ndarray) -> list[str]:
    """Names of the robots whose tracked pose is lost (``pose_lost`` ``[N]``)."""
    return [robots[int(i)] for i in np.flatnonzero(pose_lost)]


def changes(robots: Sequence[str], was_lost: np.ndarray, lost: np.ndarray,
            pose_timeout_s: float) -> tuple[list[str], list[str]]:
    """(warnings, infos) to log for robots lost and tracked again between two steps."""
    warnings = [f"{robots[int(i)]} lost: no tracked pose for {pose_timeout_s} s"
                for i in np.flatnonzero(lost & ~was_lost)]
    infos = [f"{robots[int(i)]} tracked again" for i in np.flatnonzero(was_lost & ~lost)]
    return warnings, infos


def tracking_record(pose_timeout_s: float, robots: Sequence[str], lost: np.ndarray,
                    lost_step: np.ndarray, losses: np.ndarray) -> result.Tracking:
    """result.json's rig-mode block: which robots' tracked poses are ``lost`` ``[N]``, since
    which step (``lost_step``, -1: not lost) and how often (``losses``)."""
    return result.Tracking(
        pose_timeout_s, tuple(lost_robots(robots, lost)),
        tuple(result.TrackedRobot(r, bool(lost[i]),
                                  int(lost_step[i]) if lost_step[i] >= 0 else None,
                                  int(losses[i]))
              for i, r in enumerate(robots)))
