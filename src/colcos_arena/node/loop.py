"""The arena's loop: one trial in one phase, events in and effects out (no rclpy).

The node turns its callbacks and timers into the events below and carries out the effects
that each returns (``colcos_arena.node.effects``, with the phases). The phases: ``STARTING``
(the start-up barrier, ``startup``), ``RUNNING`` (step k's readings are out: lockstep waits
for every robot's answer, ``answers``; real time takes whatever came at each tick),
``CONFIRMING`` (lockstep: every robot answered, the recorder has yet to confirm the step,
``step_barrier``), ``PAUSED`` (paced lockstep: the next step waits for its wall time,
``pacing``) and ``ENDED`` (the result is written). Wall times are arguments (``now``,
seconds on one monotonic clock); ``clock_ns`` is the node's clock, a real-time step's stamp.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

from colcos_arena.node import pacing, startup, status
from colcos_arena.node.answers import Answers, Fit
from colcos_arena.node.effects import (Effect, End, Level, Log, Phase, Publish, Resend, Ticks,
                                       WakeIn, WriteResult)
from colcos_arena.node.single import SingleTrial
from colcos_arena.node.step_barrier import StepBarrier
from colcos_interfaces_py import names, release
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.release import Refusal
from colcos_interfaces_py.spec import DEFAULT_SPEC, RobotSpec
from colcos_interfaces_py.world import Timing, WorldConfig

WATCHDOG_S = 0.02  # lockstep: deadlines, resends and the recorder are looked at this often


class Loop:
    """One trial of ``config`` as the arena runs it, lockstep or real time, sim or rig.

    ``wait_for``, ``status_listeners``: as ``startup.Barrier``; ``wait_for_recorder``: the
    recorder takes part (lockstep: in the step barrier, once :meth:`join_recorder` names the
    topics); ``pace``: as ``pacing``; ``created_at``: when start-up began.
    """

    def __init__(self, config: WorldConfig, *, created_at: float,
                 wait_for: Collection[str] = (), status_listeners: Collection[str] = (),
                 wait_for_recorder: bool = False, pace: float = 0.0,
                 spec: RobotSpec = DEFAULT_SPEC) -> None:
        trial = config.trial
        self.config = config
        self.timing = trial.timing
        self.pace = pacing.check(pace, trial.timing)
        self.trial = SingleTrial(config, spec)
        self.robots = self.trial.robots
        self.phase = Phase.STARTING
        self.recorder_joins = wait_for_recorder
        self.gated = wait_for_recorder and trial.timing is Timing.LOCKSTEP
        self.barrier: StepBarrier | None = None
        if wait_for_recorder and names.BAG_RECORDER_NODE not in wait_for:
            wait_for = (*wait_for, names.BAG_RECORDER_NODE)
        self.startup = startup.Barrier(
            created_at=created_at, startup_timeout_s=trial.startup_timeout_s,
            wait_for=wait_for, status_listeners=status_listeners,
            rig=self.trial.rig is not None)
        self.answers = Answers(len(self.robots), response_timeout_s=trial.response_timeout_s,
                               startup_timeout_s=trial.startup_timeout_s,
                               timing=trial.timing, check_stamps=self.trial.rig is None)
        self.report = status.Reporter(trial.status_period_s, trial.progress_period_s)
        self.started_at: float | None = None
        self.missing = list(self.robots)  # robots not there at the last start-up check

    @property
    def awaits_recorder(self) -> bool:
        """A request of the step barrier is out and not confirmed yet."""
        return self.barrier is not None and self.barrier.waiting

    def join_recorder(self, topics: Sequence[str]) -> None:
        """Lockstep with the recorder: the step barrier counts the messages on ``topics``."""
        if self.gated:
            self.barrier = StepBarrier(topics, timeout_s=self.config.trial.response_timeout_s)

    def counted(self, topic: str) -> None:
        """The node sent or took a message on ``topic`` (each robot's wheel_cmd: taken)."""
        if self.barrier is not None:
            self.barrier.count(topic)

    def opening(self, now: float) -> list[Effect]:
        """The node is up: what it says, and the status ``waiting``."""
        lines = status.opening_lines(self.config, rig=self.trial.rig is not None,
                                     recorder_waits=self.gated,
                                     recorder_joins=self.recorder_joins)
        return [Log(Level.INFO, line) for line in lines] + self._status(now, force=True)

    def check_startup(self, now: float, missing: Sequence[str], unmatched: Sequence[str] = (),
                      absent: Sequence[str] = (), clock_ns: int = 0) -> list[Effect]:
        """A look at the graph (``startup.Barrier.check``'s values)."""
        if self.phase is not Phase.STARTING:
            return []
        self.missing = list(missing)
        decision = self.startup.check(now, missing, unmatched, absent)
        if decision.action is startup.Action.WAIT:
            return []
        if decision.action is startup.Action.TIME_OUT:
            return [Log(Level.ERROR, decision.message),
                    *self._end(now, interrupted=False, stopped=decision.message, code=1)]
        if decision.action is startup.Action.START_UNMATCHED:
            return [Log(Level.WARNING, decision.message), *self._start(now, clock_ns)]
        return self._start(now, clock_ns)

    def tick(self, now: float, clock_ns: int = 0) -> list[Effect]:
        """The :class:`Ticks` timer: lockstep's watchdog, or real time's step."""
        if self.timing is Timing.LOCKSTEP:
            return self._watchdog(now)
        if self.phase is not Phase.RUNNING:
            return []
        limits = self.answers.limits_s()
        out: list[Effect] = []
        for i in self.answers.silent(now, self.trial.responsive):
            out.append(Log(Level.ERROR, f"{self.robots[i]} sent no command for "
                           f"{limits[i]:g} s: marked unresponsive"))
            self.trial.lose(i)
        return out + self._finish_step(now, clock_ns)

    def wake(self, now: float) -> list[Effect]:
        """The :class:`WakeIn` timer: a paced step's wall time may have come."""
        return self._begin_step(now) if self.phase is Phase.PAUSED else []

    def command(self, i: int, now: float, stamp: int, left: float, right: float
                ) -> list[Effect]:
        """Robot i's wheel command (rad/s) answering the readings stamped ``stamp``."""
        if self.phase not in (Phase.RUNNING, Phase.CONFIRMING):
            return []  # nothing is awaited (paced: between steps; a hold-still command)
        out: list[Effect] = []
        if not self.trial.responsive[i]:
            if not self.answers.rejoin(i, stamp, now):
                return []  # a late answer of the lost one
            self.trial.rejoin(i)
            out.append(Log(Level.WARNING, f"{self.robots[i]} answers again at t = "
                           f"{self.answers.stamp / 1e9:.3f} s: rejoined where it stands"))
        fit = self.answers.fit(stamp)
        if fit is Fit.LATE:
            self.report.late_commands += 1
        elif fit is Fit.WRONG:
            return out + self.report.reject("wheel_cmd stamp", (
                f"{self.robots[i]} wheel_cmd stamp {stamp} ns, expected "
                f"{self.answers.stamp} ns (the reading it answers)"))
        self.trial.commands[i] = (left, right)
        if fit is Fit.CURRENT:
            self.answers.heard(i, now)
            out += self._answer(i, now)
        return out

    def bad_command(self, i: int, err: MessageFormatError, now: float) -> list[Effect]:
        """Robot i sent a malformed wheel command: zero (safe) and, once the trial has
        started, its answer."""
        out = self.report.reject(err.kind, f"{self.robots[i]} {err}")
        self.trial.commands[i] = 0.0  # keep the robot safe, and count it as its answer
        if self.started_at is not None:
            out += self._answer(i, now)
        return out

    def tracked_pose(self, i: int, pose: Sequence[float], frame_id: str, now: float
                     ) -> list[Effect]:
        """Rig mode: robot i's tracked pose (x, y, heading) in ``frame_id`` arrived."""
        problem = self.trial.track_pose(i, pose, frame_id, now)
        return [] if problem is None else self.report.reject(
            "tracked_pose", f"{self.robots[i]} {problem}")

    def release(self, i: int) -> tuple[Refusal | None, list[Effect]]:
        """Robot i asks to release: the answer (None: released) and its log line."""
        refusal = self.trial.release(i)
        line = f"{self.robots[i]} release at t = {self.trial.sim.time_s:.1f} s: "
        return refusal, [Log(Level.INFO if refusal is None else Level.WARNING,
                             line + release.message(refusal))]

    def recorded(self, total: int, now: float) -> list[Effect]:
        """The recorder confirmed counts summing to ``total``."""
        if self.barrier is None:
            return []
        was_lost = self.barrier.lost
        out: list[Effect] = []
        if self.barrier.confirm(total) and self.phase is Phase.CONFIRMING:
            out = self._finish_step(now)
        if was_lost:
            out.append(Log(Level.WARNING, f"the recorder confirms again at t = "
                           f"{self.answers.stamp / 1e9:.3f} s: waited for again"))
        return out

    def linger(self, now: float) -> list[Effect]:
        """After the end: a trial that ran asks the recorder to confirm its last messages
        (:attr:`awaits_recorder` until it does or is given up on, at :meth:`tick`)."""
        if self.barrier is None or self.started_at is None:
            return []
        return self.barrier.asked(now, self.answers.stamp)

    def interrupt(self, now: float) -> list[Effect]:
        """Ctrl-C, SIGTERM: the result of the trial or the start-up so far; a trial that has
        ended keeps its result."""
        return [*self._end(now, interrupted=True), Log(Level.WARNING, "interrupted")]

    def _start(self, now: float, clock_ns: int) -> list[Effect]:
        self.started_at = now
        self.answers.start(now)
        self.trial.place()
        self.phase = Phase.RUNNING
        out: list[Effect] = [Log(Level.INFO, "all robots present; trial starts")]
        out += self._status(now, force=True)  # "running" at once: listeners date the start
        out += self._publish(now, clock_ns)
        lockstep = self.timing is Timing.LOCKSTEP
        return [*out, Ticks(WATCHDOG_S if lockstep else self.config.dt)]

    def _watchdog(self, now: float) -> list[Effect]:
        """Lockstep: resend first readings (lost if sent just before the robot's subscriber
        matched; once matched, reliable QoS delivers every one, and repeats are harmless),
        mark robots that stopped answering, look after a request to the recorder."""
        if self.phase is Phase.CONFIRMING or (self.phase is Phase.ENDED
                                              and self.awaits_recorder):
            assert self.barrier is not None  # a request is out
            lost, out = self.barrier.watch(now, self.answers.stamp)
            if lost and self.phase is Phase.CONFIRMING:
                out += self._finish_step(now)
            return out
        if self.phase is not Phase.RUNNING:
            return []
        deadline = self.answers.check(now)
        out = [Resend(i) for i in deadline.resend]
        for loss in deadline.lose:
            out.append(Log(Level.ERROR, f"{self.robots[loss.robot]} did not answer t = "
                           f"{self.answers.stamp / 1e9:.3f} s within {loss.limit_s} s: "
                           "marked unresponsive"))
            self.trial.lose(loss.robot)
        if deadline.complete:
            out += self._step_answered(now)
        return out

    def _answer(self, i: int, now: float) -> list[Effect]:
        if self.answers.answer(i) and self.phase is not Phase.ENDED:
            return self._step_answered(now)
        return []

    def _step_answered(self, now: float) -> list[Effect]:
        """Every robot answered (or was lost): the step is over, once the recorder (if
        waited for) has confirmed that it has every message of it."""
        if self.phase is Phase.PAUSED:
            return []  # it is over already
        asked = [] if self.barrier is None else self.barrier.asked(now, self.answers.stamp)
        if asked:
            self.phase = Phase.CONFIRMING
            return asked
        return self._finish_step(now)

    def _finish_step(self, now: float, clock_ns: int = 0) -> list[Effect]:
        """Apply the commands, referee, and on to the next step (or the end)."""
        self.trial.judge()
        out = self._status(now, force=self.trial.finished)
        if self.trial.finished:
            return out + self._end(now, interrupted=False)
        warnings, infos = self.trial.advance(now)
        out += [Log(Level.WARNING, line) for line in warnings]
        out += [Log(Level.INFO, line) for line in infos]
        return out + self._begin_step(now, clock_ns)

    def _begin_step(self, now: float, clock_ns: int = 0) -> list[Effect]:
        """Publish this step's readings now, or (paced) once its wall time is due."""
        wait_ns = pacing.wait_ns(self.started_at or 0.0, self.trial.sim.time_s, self.pace, now)
        if wait_ns > 0:
            self.phase = Phase.PAUSED
            return [WakeIn(wait_ns)]
        return self._publish(now, clock_ns)

    def _publish(self, now: float, clock_ns: int) -> list[Effect]:
        """Step k's messages at t_k (sim time in lockstep, the node's clock in real time)."""
        lockstep = self.timing is Timing.LOCKSTEP
        stamp = self.trial.sim.step * self.config.dt_ns if lockstep else clock_ns
        self.phase = Phase.RUNNING
        self.answers.published(stamp, self.trial.responsive, now)
        return [Publish(stamp)]

    def _rtf(self, now: float) -> float:
        wall = now - self.started_at if self.started_at is not None else 0.0
        return status.real_time_factor(self.trial.sim.time_s, wall)

    def _status(self, now: float, force: bool = False) -> list[Effect]:
        if not self.report.due(self.trial.sim.time_s, force):  # state gathered when due only
            return []
        return self.report.status(
            self.trial.state(), running=self.started_at is not None, force=force,
            real_time_factor=self._rtf(now), lost=self.trial.lost_robots(),
            stamp=self.answers.stamp)

    def _end(self, now: float, *, interrupted: bool, stopped: str | None = None,
             code: int = 0) -> list[Effect]:
        """The result of a refereed or interrupted trial, or (``stopped``: why) of one that
        never began; in start-up with the robots that were there."""
        if self.phase is Phase.ENDED:
            return []
        in_startup = self.started_at is None
        self.trial.log_poses()  # the final state, with releases made during the last step
        self.phase = Phase.ENDED
        return [WriteResult(
            interrupted=interrupted,
            wall_s=0.0 if self.started_at is None else now - self.started_at,
            real_time_factor=self._rtf(now), late_commands=self.report.late_commands,
            resent_readings=self.answers.resends, rejected=dict(self.report.rejected),
            phase="start-up" if in_startup else "trial", stopped=stopped,
            present=[r for r in self.robots if r not in self.missing] if in_startup
            else None), End(code)]
