"""The arena's trial: trial 0 of a batch of one (the one place that indexes the batch axis),
with what the arena keeps beside it: each robot's latest command, the pose log and, in rig
mode, the tracked poses."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from colcos_arena import trajectory
from colcos_arena.node import rig
from colcos_arena.tracked import TrackedSimulation
from colcos_arena.trial import Simulation
from colcos_interfaces_py import names
from colcos_interfaces_py.release import Refusal
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import ArenaMode, WorldConfig


class SingleTrial:
    """One trial of ``config`` (its seed), simulated or, in rig mode, tracked.

    ``rig`` is the mode, asked one way: the tracked simulation in rig mode, else None.
    """

    def __init__(self, config: WorldConfig, spec: RobotSpec) -> None:
        tracked = config.trial.mode is ArenaMode.RIG
        self.sim = (TrackedSimulation if tracked else Simulation)(
            config, [config.trial.seed], spec)
        self.rig = self.sim if isinstance(self.sim, TrackedSimulation) else None
        n = config.robots.count
        self.robots = [names.robot_name(i + 1) for i in range(n)]
        self.commands = np.zeros((n, 2))  # each robot's latest command (rad/s)
        self.poses = trajectory.PoseLog()
        self.tracked = rig.TrackedPoses(n)

    @property
    def responsive(self) -> np.ndarray:
        """``[N]`` robots answering (not marked unresponsive)."""
        return np.asarray(self.sim.responsive[0])

    @property
    def finished(self) -> bool:
        return bool(self.sim.finished[0])

    @property
    def pose_lost(self) -> np.ndarray:
        """``[N]`` rig mode: robots whose tracked pose is lost (none outside rig mode)."""
        if self.rig is None:
            return np.zeros(len(self.robots), dtype=bool)
        return np.asarray(self.rig.pose_lost[0])

    def lost_robots(self) -> list[str] | None:
        """Rig mode: the robots whose tracked pose is lost; None outside rig mode."""
        return None if self.rig is None else rig.lost_robots(self.robots, self.pose_lost)

    def release(self, i: int) -> Refusal | None:
        """Robot i's release request: its refusal, or None (released)."""
        return self.sim.release(0, i)

    def lose(self, i: int) -> None:
        """Mark robot i unresponsive at this step and hold it still."""
        self.sim.mark_unresponsive(0, i)
        self.commands[i] = 0.0

    def rejoin(self, i: int) -> None:
        self.sim.mark_responsive(0, i)

    def track_pose(self, i: int, pose: Sequence[float], frame_id: str, now: float
                   ) -> str | None:
        """Rig mode: keep robot i's pose in ``frame_id``, arrived at ``now``; or why not."""
        problem = self.tracked.problem(pose, frame_id)
        if problem is None:
            self.tracked.keep(i, pose, now)
        return problem

    def place(self) -> None:
        """The start: in rig mode every robot's first tracked pose is its start pose."""
        if self.rig is not None:
            self.rig.place(self.tracked.poses.copy())
        self.log_poses()

    def judge(self) -> None:
        """Take every robot's latest command and referee the step."""
        self.sim.apply(self.commands[None].copy())
        self.sim.judge()

    def advance(self, now: float) -> tuple[list[str], list[str]]:
        """On to the next step (rig mode: the poses tracked by ``now``); returns rig mode's
        (warnings, infos) for robots lost and tracked again."""
        changes: tuple[list[str], list[str]] = ([], [])
        if self.rig is not None:
            was_lost = self.pose_lost.copy()
            self.rig.track(self.tracked.poses.copy(), self.tracked.ages(now))
            changes = rig.changes(self.robots, was_lost, self.pose_lost,
                                  self.sim.config.trial.pose_timeout_s)
        else:
            self.sim.advance()
        self.log_poses()
        return changes

    def log_poses(self) -> None:
        self.poses.add(self.sim.time_s, self.sim.poses[0], self.sim.released[0])
