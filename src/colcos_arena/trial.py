"""A batch of simulated trials of one world: physics, sensing, releases and the referee.

The arena node runs a batch of one; the batch engine runs many. Both drive it the same way,
once per control step k (time t_k = k * dt):

    counts, ranges = sim.readings()        # what the robots sense at t_k
    refusal = sim.release(b, i)            # a stopped robot's release request (any order;
                                           # release_all: many at once)
    sim.apply(wheels)                      # the robots' commands answering t_k
    sim.judge()                            # referee at t_k; finished trials stop here
    sim.advance()                          # integrate to t_k+1 (unfinished trials)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from colcos_arena import collisions, kinematics, pheromones, placement, referee, sensors
from colcos_arena.field import FEW_SOURCES
from colcos_arena.screen import render_layers
from colcos_interfaces_py.release import Refusal
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import Sensing, WorldConfig

# Per-trial state: arrays with a leading batch axis (what the batch engine's compaction,
# ``colcos_experiments.engine``, takes apart and puts back).
PER_TRIAL = ("goals", "poses", "wheels", "released", "release_xy", "stop_step",
             "release_step", "deposit_xy", "deposit_made", "deposit_step", "responsive",
             "lost_step", "rejoin_step", "finished", "success", "finish_step")


class Simulation:
    """State of ``len(seeds)`` trials of ``config``, advanced in lockstep."""

    def __init__(self, config: WorldConfig, seeds: Sequence[int], spec: RobotSpec) -> None:
        self.config = config.check()
        self.spec = spec
        self.seeds = tuple(int(s) for s in seeds)
        b = len(self.seeds)
        n = config.robots.count
        goals = placement.goal_positions(config)
        self.goals = np.broadcast_to(goals, (b,) + goals.shape).copy()
        self.poses = np.stack([placement.initial_poses(config, spec, seed=s, goals=goals)
                               for s in self.seeds])
        if self.poses.shape != (b, n, 3):
            raise ValueError(f"initial poses {self.poses.shape}, expected {(b, n, 3)}")
        self.wheels = np.zeros((b, n, 2))
        self.released = np.zeros((b, n), dtype=bool)
        self.release_xy = np.zeros((b, n, 2))
        self.stop_step = np.full((b, n), -1, dtype=np.int64)
        self.release_step = np.full((b, n), -1, dtype=np.int64)
        # The same releases as deposits, in the order they were made (robots of one step by
        # number; robots yet to release last), as sensing and the screen sum them
        # (pheromones.release_layer); kept here so that no step has to sort them.
        self.deposit_xy = self.release_xy.copy()
        self.deposit_made = self.released.copy()
        self.deposit_step = self.release_step.copy()
        self.responsive = np.ones((b, n), dtype=bool)
        self.lost_step = np.full((b, n), -1, dtype=np.int64)
        self.rejoin_step = np.full((b, n), -1, dtype=np.int64)  # when it last answered again
        self.finished = np.zeros(b, dtype=bool)
        self.success = np.zeros(b, dtype=bool)
        self.finish_step = np.full(b, -1, dtype=np.int64)
        self.step = 0
        self.field_version = 0  # bumped whenever the screen image changes
        self.evolving = pheromones.evolving(config)  # a field that changes with time
        self._sensed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # last sensed

    def forget_readings(self) -> None:
        """Drop the last readings kept for reuse (after the state was replaced wholesale)."""
        self._sensed = None

    @property
    def time_s(self) -> float:
        return self.step * self.config.dt

    def trial_time_s(self, trial: int) -> float:
        """Sim time of one trial: where it ended, or now if it is still running."""
        step = self.finish_step[trial] if self.finished[trial] else self.step
        return float(step) * self.config.dt

    @property
    def zero(self) -> np.ndarray:
        """``[B, N]`` whether the last applied command was zero (the robot stands still)."""
        zero: NDArray[np.bool_] = (self.wheels[..., 0] == 0.0) & (self.wheels[..., 1] == 0.0)
        return zero

    @property
    def done(self) -> np.ndarray:
        """``[B, N]`` finished robots: released (or, in the ablation, stopped)."""
        if self.config.repellent.enabled:
            return self.released
        # Ablation: stopped = answering zero for at least two steps in a row (a single zero,
        # e.g. for a malformed reading, is not a stop); lost robots are not stopped.
        return self.zero & (self.stop_step >= 0) & (self.stop_step < self.step) & self.responsive

    def readings(self) -> tuple[np.ndarray, np.ndarray]:
        """(counts ``[B, N, 4, 4]`` uint16, proximity ranges ``[B, N, K]``) at t_k."""
        return self._colour_counts(), sensors.proximity(self.poses, self.spec,
                                                        self.config.arena)

    def _colour_counts(self) -> np.ndarray:
        """Colour counts ``[B, N, 4, 4]``, computed afresh only for the robots that moved
        or whose trial's field changed since the last call (the others read the same)."""
        few = max(self.goals.shape[1], self.released.shape[1]) <= FEW_SOURCES
        last = self._sensed
        if last is None or not few or self.evolving or last[0].shape != self.poses.shape:
            raw = self._counts_at(self.poses, self.goals, self.deposit_xy, self.deposit_made,
                                  self.deposit_step)
        else:
            poses, released, raw = last
            stale = ((self.poses[..., 0] != poses[..., 0]) | (self.poses[..., 1] != poses[..., 1])
                     | (self.poses[..., 2] != poses[..., 2])
                     | (self.released != released).any(axis=-1, keepdims=True))
            b, i = np.nonzero(stale)
            if 2 * b.size > stale.size:  # most moved: one pass over all is cheaper
                raw = self._counts_at(self.poses, self.goals, self.deposit_xy,
                                      self.deposit_made, self.deposit_step)
            elif b.size:
                raw = raw.copy()
                raw[b, i] = self._counts_at(self.poses[b, i][:, None], self.goals[b],
                                            self.deposit_xy[b], self.deposit_made[b],
                                            self.deposit_step[b])[:, 0]
        self._sensed = (self.poses.copy(), self.released.copy(), raw)
        return raw

    def _counts_at(self, poses: np.ndarray, goals: np.ndarray, release_xy: np.ndarray,
                   released: np.ndarray, release_step: np.ndarray) -> np.ndarray:
        """Colour counts of robots at ``poses[B', R, 3]`` in trials with these sources (the
        releases as deposits, ``deposit_*``)."""
        cfg = self.config
        points = sensors.sensor_points(poses, self.spec)
        layers = pheromones.layers(cfg, goals, release_xy, released, release_step * cfg.dt)
        colour = sensors.layer_levels(points, layers, self._field_time(release_step), cfg.arena,
                                      cfg.trial.sensing, self.spec)
        return sensors.counts(colour, self.spec)

    def _field_time(self, release_step: np.ndarray) -> float | np.ndarray:
        """Sim time of the field the sensors read: now (analytic sensing), or that of the
        image on the screen (screen sensing; per trial, ``pheromones.image_steps``)."""
        if not self.evolving or self.config.trial.sensing is Sensing.ANALYTIC:
            return self.time_s
        return pheromones.image_steps(self.config, self.step, release_step) * self.config.dt

    def release(self, trial: int, robot: int) -> Refusal | None:
        """Write repellent at robot ``robot`` (0-based)'s tracked pose, if it may release:
        the release service's answer, its refusal or None (released)."""
        return self.release_all(np.array([trial]), np.array([robot]))[0]

    def release_all(self, trials: np.ndarray, robots: np.ndarray) -> list[Refusal | None]:
        """:meth:`release` for many requests (distinct robots) at once: each one's refusal,
        or None where it released (a request's outcome does not depend on the others)."""
        b, n = len(self.seeds), self.config.robots.count
        trials, robots = np.asarray(trials), np.asarray(robots)
        known = (trials >= 0) & (trials < b) & (robots >= 0) & (robots < n)
        refusal: list[Refusal | None] = [None if k else Refusal.UNKNOWN for k in known]
        at = np.flatnonzero(known)
        undecided = np.ones(at.size, dtype=bool)
        for reason, applies in self._refusals(trials[at], robots[at]):
            hit = undecided & applies
            for k in np.flatnonzero(hit):
                refusal[at[k]] = reason
            undecided &= ~hit
        ok = at[undecided]
        t, r = trials[ok], robots[ok]
        if ok.size:
            self.released[t, r] = True
            self.release_xy[t, r] = self.poses[t, r, :2]
            self.release_step[t, r] = self.step
            self.order_deposits(np.unique(t))
            self.field_version += int(ok.size)
        return refusal

    def _refusals(self, t: np.ndarray, r: np.ndarray) -> list[tuple[Refusal, np.ndarray]]:
        """The refusals of known robots ``(t, r)`` in precedence order, each with where it
        applies (``Refusal`` lists the order)."""
        return [(Refusal.DISABLED, np.full(t.shape, not self.config.repellent.enabled)),
                (Refusal.FINISHED, self.finished[t]),
                (Refusal.UNRESPONSIVE, ~self.responsive[t, r]),
                (Refusal.ALREADY_RELEASED, self.released[t, r]),
                (Refusal.MOVING, np.any(self.wheels[t, r] != 0.0, axis=-1))]

    def order_deposits(self, trials: np.ndarray | slice = slice(None)) -> None:
        """Rewrite ``deposit_*`` of ``trials`` from their releases, in the order made (done by
        every release; call it after writing ``released`` or ``release_*`` yourself)."""
        order = pheromones.release_order(self.released[trials], self.release_step[trials])
        self.deposit_xy[trials] = np.take_along_axis(self.release_xy[trials], order[..., None],
                                                     axis=1)
        self.deposit_made[trials] = np.take_along_axis(self.released[trials], order, axis=1)
        self.deposit_step[trials] = np.take_along_axis(self.release_step[trials], order, axis=1)

    def apply(self, wheels: np.ndarray) -> None:
        """Take the commands ``[B, N, 2]`` (rad/s) that answer t_k; lost robots stand still."""
        if wheels.shape != self.wheels.shape:
            raise ValueError(f"wheel commands {wheels.shape}, expected {self.wheels.shape}")
        wheels = self.spec.saturate(wheels)
        if not self.responsive.all():
            wheels[~self.responsive] = 0.0
        if self.finished.any():
            wheels[self.finished] = self.wheels[self.finished]
        self.wheels = wheels
        zero = self.zero
        active = ~self.finished[:, None]
        # stop_step: the step at which the robot's current run of zero commands began.
        stop_step = self.stop_step.copy()
        stop_step[active & zero & (stop_step < 0)] = self.step
        stop_step[active & ~zero] = -1
        self.stop_step = stop_step

    def mark_unresponsive(self, trial: int, robot: int) -> None:
        """Treat a robot that stopped answering as stopped with zero speed."""
        if self.responsive[trial, robot]:
            self.responsive[trial, robot] = False
            self.lost_step[trial, robot] = self.step
            self.wheels[trial, robot] = 0.0

    def mark_responsive(self, trial: int, robot: int) -> None:
        """A robot marked unresponsive answers again (a restarted process): it rejoins.

        It goes on from where it stands; what it had released stays released (a second
        release call is refused as already released), and ``lost_step`` keeps when it was
        lost.
        """
        if not self.responsive[trial, robot]:
            self.responsive[trial, robot] = True
            self.rejoin_step[trial, robot] = self.step

    def assigned(self) -> np.ndarray:
        """``[B, N]`` goal index held by each done robot, or -1."""
        return referee.assign_goals(self.poses[..., :2], self.done, self.goals,
                                    self.config.trial.success_tolerance_m)

    def judge(self) -> None:
        """Referee at t_k: success, everyone finished, or time-out ends a trial."""
        live = ~self.finished
        goal_count = self.goals.shape[1]
        done = self.done
        # Success needs at least as many done robots as goals: only such trials are refereed.
        ok = np.zeros_like(live)
        candidates = np.flatnonzero(live & (done.sum(axis=-1) >= goal_count))
        if candidates.size:
            ok[candidates] = referee.deployed(referee.assign_goals(
                self.poses[candidates, :, :2], done[candidates], self.goals[candidates],
                self.config.trial.success_tolerance_m), goal_count)
        settled = (done | ~self.responsive).all(axis=-1)
        timed_out = self.time_s >= self.config.trial.t_out_s
        ending = live & (ok | settled | timed_out)
        if ending.any():
            self.success = np.where(ending, ok, self.success)
            self.finish_step = np.where(ending, self.step, self.finish_step)
            self.finished = self.finished | ending

    def advance(self) -> None:
        """Integrate the unfinished trials over one control step, with contacts."""
        speed, rate = kinematics.body_velocity(self.wheels, self.spec)
        moved = kinematics.integrate(self.poses, speed, rate, self.config.dt)
        arena = self.config.arena
        xy = collisions.resolve(self.poses[..., :2], moved[..., :2], self.spec.radius_m,
                                arena.width_m, arena.height_m, fixed=self.zero)
        moved[..., :2] = xy
        if self.finished.any():
            moved[self.finished] = self.poses[self.finished]
        self.poses = moved
        self._tick()

    def _tick(self) -> None:
        """On to t_k+1; an evolving field gets a new image once an image period."""
        self.step += 1
        if self.evolving and pheromones.image_epoch(self.config, self.time_s) != \
                pheromones.image_epoch(self.config, (self.step - 1) * self.config.dt):
            self.field_version += 1

    def image(self, trial: int = 0) -> np.ndarray:
        """The screen image ``[H, W, 3]`` uint8 of one trial."""
        cfg = self.config
        t = trial + 1
        steps = self.deposit_step[trial:t]
        layers = pheromones.layers(cfg, self.goals[trial:t], self.deposit_xy[trial:t],
                                   self.deposit_made[trial:t], steps * cfg.dt)
        shown = pheromones.image_steps(cfg, self.step, steps)[0] * cfg.dt
        return render_layers(layers, float(shown), cfg.arena)

    def verdict(self, trial: int = 0) -> referee.Verdict:
        """The referee's account of one trial."""
        done_word = "released" if self.config.repellent.enabled else "stopped"
        timed_out = bool(self.finished[trial] and not self.success[trial]
                         and self.time_s >= self.config.trial.t_out_s
                         and not (self.done[trial] | ~self.responsive[trial]).all())
        return referee.verdict(self.assigned()[trial], self.done[trial],
                               self.responsive[trial], self.goals.shape[1], timed_out,
                               done_word)
