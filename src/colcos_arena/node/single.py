"""The arena's trial: trial 0 of a batch of one (the one place that indexes the batch axis),
with what the arena keeps beside it: each robot's latest command, the pose log and, in rig
mode, the tracked poses."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from colcos_arena import result, trajectory
from colcos_arena.node import rig
from colcos_arena.tracked import TrackedSimulation
from colcos_arena.trial import Simulation
from colcos_interfaces_py import names
from colcos_interfaces_py.release import Refusal
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import ArenaMode, WorldConfig


@dataclass(frozen=True)
class TrialState:
    """Trial 0 of a batch at one step: what ``/arena/status`` and the progress line say."""

    time_s: float
    step: int
    goals: int
    done: np.ndarray  # [N] released (or stopped, in the ablation)
    assigned: np.ndarray  # [N] the goal each robot holds, -1 for none
    responsive: np.ndarray  # [N]
    finished: bool
    success: bool
    reason: str  # the referee's, once finished; "" before
    repellent: bool  # the world has the repellent (robots release)

    @classmethod
    def of(cls, sim: Simulation) -> TrialState:
        """Trial 0 of ``sim`` now."""
        finished = bool(sim.finished[0])
        return cls(sim.time_s, sim.step, sim.goals.shape[1], sim.done[0].copy(),
                   sim.assigned()[0], sim.responsive[0].copy(), finished,
                   bool(sim.success[0]), sim.verdict(0).reason if finished else "",
                   sim.config.repellent.enabled)

    @property
    def robots(self) -> int:
        return int(self.done.size)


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
        self.pose_log = trajectory.PoseLog()
        self.tracked = rig.TrackedPoses(n)

    def state(self) -> TrialState:
        """The trial now, as the status says it."""
        return TrialState.of(self.sim)

    @property
    def poses(self) -> np.ndarray:
        """``[N, 3]`` every robot's pose (x, y m; heading rad)."""
        return np.asarray(self.sim.poses[0])

    def image(self) -> np.ndarray:
        """The screen's image ``[H, W, 3]``."""
        return self.sim.image(0)

    def readings(self) -> tuple[np.ndarray, np.ndarray]:
        """Every robot's (colour counts ``[N, 4, 4]``, proximity ranges ``[N, B]``)."""
        raw, ranges = self.sim.readings()
        return raw[0], ranges[0]

    def tracking(self) -> result.Tracking | None:
        """Rig mode: result.json's block of the robots' tracked poses; None outside."""
        if self.rig is None:
            return None
        return rig.tracking_record(self.sim.config.trial.pose_timeout_s, self.robots,
                                   self.pose_lost, self.rig.pose_lost_step[0],
                                   self.rig.losses[0])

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
        self.pose_log.add(self.sim.time_s, self.poses, self.sim.released[0])
