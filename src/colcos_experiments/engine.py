"""The batch engine: many trials of one world at once, with the robots' own controller.

It calls exactly the functions the ROS nodes call (``Simulation`` for the arena side,
``controller.perceive``, ``controller.step`` and ``controller.after_release`` for each
robot), with the robots' random streams drawn from ``robot_rng(seed, index)`` by
``controller.draw_uniforms``, as the robot node draws them.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from colcos_interfaces_py.world import WorldConfig
from colcos_arena import trial
from colcos_arena.trial import Simulation
from colcos_interfaces_py import release as release_service
from colcos_interfaces_py.seeding import robot_rng
from colcos_interfaces_py.spec import DEFAULT_SPEC, RobotSpec
from colcos_robot import controller

_BLOCK = 512  # steps of uniforms drawn at once per robot (same stream as one step at a time)


class RobotStreams:
    """Every robot's uniforms, ``[B, N, 4]`` per step, from ``robot_rng(seed, index)``."""

    def __init__(self, seeds: Sequence[int], robots: int, steps: int | None = None) -> None:
        """``steps``: how many draws are expected at most (blocks stop there; more still work)."""
        self._rngs = [[robot_rng(s, i + 1) for i in range(robots)] for s in seeds]
        self._block = np.zeros((len(seeds), robots, 0, controller.UNIFORMS_PER_STEP))
        self._next = 0
        self._left = steps
        self._robots = robots

    def subset(self, keep: np.ndarray) -> None:
        """Keep only the trials where ``keep`` (``[B]`` bool) is true."""
        self._rngs = [row for row, k in zip(self._rngs, keep) if k]
        self._block = self._block[keep]

    def draw(self) -> np.ndarray:
        if self._next >= self._block.shape[2]:
            size = _BLOCK if self._left is None or self._left <= 0 else min(_BLOCK, self._left)
            drawn = np.empty((len(self._rngs), self._robots, size, controller.UNIFORMS_PER_STEP))
            for b, row in enumerate(self._rngs):
                for i, rng in enumerate(row):
                    controller.draw_uniforms(rng, drawn[b, i])
            self._block = drawn
            self._next = 0
            if self._left is not None:
                self._left -= size
        u = self._block[:, :, self._next]
        self._next += 1
        return u


@dataclass
class BatchRun:
    """Finished batch: the simulation (final state) and optional per-step trajectories."""

    sim: Simulation
    trajectory: np.ndarray | None  # [steps + 1, B, N, 3] poses, when recorded


def run(config: WorldConfig, seeds: Sequence[int], spec: RobotSpec = DEFAULT_SPEC,
        record: bool = False, progress: Callable[[Simulation], None] | None = None) -> BatchRun:
    """Run ``len(seeds)`` trials of ``config`` to their end (success, all done or T_out).

    Finished trials leave the working batch (once a quarter of it has finished), which
    changes nothing in the others: every trial's arithmetic is its own. ``progress`` is
    called once a step with the working batch (the trials still running, and some just
    finished). With ``record`` the batch is kept whole, so that every step's poses exist.
    """
    result = Simulation(config, seeds, spec)
    sim = result
    n = config.robots.count
    live = np.arange(len(sim.seeds))
    streams = RobotStreams(sim.seeds, n, math.ceil(config.trial.t_out_s / config.dt) + 1)
    memory = controller.Memory.initial((len(sim.seeds), n))
    beams = np.asarray(spec.proximity_angles_rad)
    trajectory = [sim.poses.copy()] if record else None
    while True:
        raw, ranges = sim.readings()
        u = streams.draw()
        new_memory, wheels, release = controller.step(
            memory, controller.perceive(raw, spec),
            np.broadcast_to(beams, raw.shape[:2] + beams.shape), ranges, u, config.dt,
            config.controller, spec)
        asked = np.nonzero(release & ~sim.finished[:, None])
        if asked[0].size:
            taken = np.ones_like(release)
            for b, i, refusal in zip(*asked, sim.release_all(*asked)):
                taken[b, i] = release_service.taken(refusal)
            new_memory = controller.after_release(new_memory, memory, taken)
        memory = new_memory
        sim.apply(wheels)  # finished trials keep their last command
        sim.judge()
        if progress is not None:
            progress(sim)
        if sim.finished.all():
            break
        if not record and 4 * sim.finished.sum() >= len(live):
            if sim is not result:
                update(result, live, sim)
            keep = ~sim.finished
            sim, live = subset(sim, np.flatnonzero(keep)), live[keep]
            streams.subset(keep)
            memory = controller.Memory(memory.state[keep], memory.turn_left_rad[keep],
                                       memory.timer_s[keep])
        sim.advance()
        if trajectory is not None:
            trajectory.append(sim.poses.copy())
    if sim is not result:
        update(result, live, sim)
    return BatchRun(result, np.array(trajectory) if trajectory is not None else None)


def subset(sim: Simulation, trials: np.ndarray) -> Simulation:
    """A simulation of only ``trials`` (indices) of ``sim``, at the same step; shares
    nothing with it."""
    sub = copy.copy(sim)
    for name in trial.PER_TRIAL:
        setattr(sub, name, getattr(sim, name)[trials])
    sub.seeds = tuple(sim.seeds[int(t)] for t in trials)
    sub.forget_readings()
    return sub


def update(sim: Simulation, trials: np.ndarray, sub: Simulation) -> None:
    """Take back into ``sim`` the state of ``trials`` from ``sub`` (``subset(sim, trials)``
    advanced since)."""
    for name in trial.PER_TRIAL:
        getattr(sim, name)[trials] = getattr(sub, name)
    sim.step = sub.step
    sim.field_version = sub.field_version  # sub started from sim's and only counts up
    sim.forget_readings()
