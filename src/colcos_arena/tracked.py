"""Rig mode's trial: the same referee and releases, with poses from a camera tracker."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from colcos_arena.trial import Simulation
from colcos_interfaces_py.release import Refusal
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import WorldConfig


class TrackedSimulation(Simulation):
    """Rig mode: the same trial, referee and releases, with poses from a camera tracker.

    No physics and no sensing: ``place`` takes the first tracked poses, and ``track`` takes
    the place of ``advance`` (the step to t_k+1 with the poses tracked by then). A robot
    whose latest pose is older than ``trial.pose_timeout_s`` is lost: it keeps its last
    pose, its release is refused (``Refusal.POSE_LOST``), and it is tracked again with its
    next pose.
    """

    def __init__(self, config: WorldConfig, seeds: Sequence[int], spec: RobotSpec) -> None:
        super().__init__(config, seeds, spec)
        shape = self.responsive.shape
        self.pose_lost = np.zeros(shape, dtype=bool)
        self.pose_lost_step = np.full(shape, -1, dtype=np.int64)  # when the current loss began
        self.losses = np.zeros(shape, dtype=np.int64)  # how often each robot was lost

    def place(self, poses: np.ndarray) -> None:
        """Start poses ``[B, N, 3]`` (every robot's first tracked pose), at step 0."""
        if poses.shape != self.poses.shape or not np.isfinite(poses).all():
            raise ValueError(f"start poses {poses.shape} (finite: {np.isfinite(poses).all()}), "
                             f"expected finite {self.poses.shape}")
        self.poses = np.array(poses, dtype=np.float64)

    def track(self, poses: np.ndarray, ages_s: np.ndarray) -> None:
        """Step to t_k+1 with each robot's latest tracked pose ``[B, N, 3]``, ``ages_s`` old.

        ``ages_s`` ``[B, N]``: seconds since each pose arrived (``inf``: none yet). Robots
        with an age above ``trial.pose_timeout_s`` are lost and keep their last pose.
        """
        if poses.shape != self.poses.shape or ages_s.shape != self.pose_lost.shape:
            raise ValueError(f"tracked poses {poses.shape} and ages {ages_s.shape}, expected "
                             f"{self.poses.shape} and {self.pose_lost.shape}")
        live = ~self.finished[:, None]
        lost = live & ~(ages_s <= self.config.trial.pose_timeout_s)
        self.poses = np.where((live & ~lost)[..., None], poses, self.poses)
        self._tick()
        began = lost & ~self.pose_lost
        self.losses += began
        self.pose_lost_step = np.where(began, self.step, np.where(
            lost, self.pose_lost_step, np.where(live, -1, self.pose_lost_step)))
        self.pose_lost = np.where(live, lost, self.pose_lost)

    def _refusals(self, t: np.ndarray, r: np.ndarray) -> list[tuple[Refusal, np.ndarray]]:
        """As the simulation's, and a robot whose pose is lost may not release."""
        rules = super()._refusals(t, r)
        at = [reason for reason, _ in rules].index(Refusal.UNRESPONSIVE)
        lost = self.pose_lost[t, r] & ~self.released[t, r]
        return rules[:at] + [(Refusal.POSE_LOST, lost)] + rules[at:]
