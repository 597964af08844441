"""The arena node: the screen and the PC of the rig, simulated (ROS adapter of the trial).

Publishes /clock, the pheromone image, every robot's readings and tracked pose, serves the
robots' release requests, referees the trial and writes result.json. See docs/interfaces.md.
In rig mode (``trial.mode: rig``) it takes the poses from a tracker's
``/<robot>/tracked_pose`` and publishes no readings (the real robots sense for themselves).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.task import Future
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64
from std_srvs.srv import Trigger

from colcos_arena import trajectory
from colcos_arena.node import pacing, publish, records, rig, startup, status
from colcos_arena.node.endpoints import Endpoints
from colcos_arena.node.lockstep import Fit, Lockstep
from colcos_arena.node.recording import RecorderBarrier, Wait
from colcos_arena.tracked import TrackedSimulation
from colcos_arena.trial import Simulation
from colcos_interfaces_py import codec, names
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.errors import ConfigError, MessageFormatError
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import ArenaMode, Timing, WorldConfig
from colcos_runtime import step_barrier
from colcos_runtime.parameters import (
    Knob,
    declare_knobs,
    refuse_unknown_parameters,
    reject_changes,
)

KNOBS = [
    Knob("seed", ("trial.seed",)),
    Knob("robots", ("robots.count",)),
    Knob("sigma_a", ("attractive.sigma_x_m", "attractive.sigma_y_m"),
         "sigma of the attractive pheromone (m), both axes"),
    Knob("sigma_r", ("repellent.sigma_x_m", "repellent.sigma_y_m"),
         "sigma of the repellent pheromone (m), both axes"),
    Knob("repellent", ("repellent.enabled",)),
    Knob("timing", ("trial.timing",)),
    Knob("mode", ("trial.mode",)),
    Knob("pose_timeout_s", ("trial.pose_timeout_s",)),
    Knob("sensing", ("trial.sensing",)),
    Knob("t_out_s", ("trial.t_out_s",)),
    Knob("control_rate_hz", ("trial.control_rate_hz",)),
    Knob("response_timeout_s", ("trial.response_timeout_s",)),
    Knob("startup_timeout_s", ("trial.startup_timeout_s",)),
]
_WATCHDOG_S = 0.02


class ArenaNode(Node):
    """The arena of one trial, lockstep or real-time.

    ``wait_for``: nodes that must listen to every topic we publish before the trial starts;
    ``status_listeners``: nodes that must listen to ``/arena/status`` before it starts (in rig
    mode the serial bridge, which passes readings and commands only while the trial runs;
    without them the start-up times out);
    ``wait_for_recorder``: in lockstep, a step is over only once the recorder has every
    message of it (``colcos_arena.node.recording``); ``pace``: lockstep at most that many
    times real time (0: as fast as the robots answer; ``colcos_arena.node.pacing``).
    """

    def __init__(self, config: WorldConfig, out_dir: Path, wait_for: tuple[str, ...] = (),
                 wait_for_recorder: bool = False, pace: float = 0.0,
                 status_listeners: tuple[str, ...] = ()) -> None:
        super().__init__(names.ARENA_NODE)
        self.config = world_config.with_overrides(config, declare_knobs(self, config, KNOBS))
        self.out_dir = Path(self.declare_parameter("out_dir", str(out_dir), ParameterDescriptor(
            name="out_dir", type=ParameterType.PARAMETER_STRING, read_only=True,
            description="run directory for result.json and trajectory.csv (--out)")).value)
        try:
            pace = self.declare_parameter("pace", float(pace), ParameterDescriptor(
                name="pace", type=ParameterType.PARAMETER_DOUBLE, read_only=True,
                floating_point_range=[FloatingPointRange(from_value=0.0,
                                                         to_value=pacing.MAX_PACE)],
                description="lockstep: at most this many times real time, to watch a run "
                "live (0: as fast as the robots answer; --pace)")).value
        except (ParameterException, TypeError) as err:
            raise ConfigError(f"parameter pace: {err}") from err
        refuse_unknown_parameters(self)
        trial = self.config.trial
        self.pace = pacing.check(pace, trial.timing)
        self.spec = DEFAULT_SPEC
        self.rig = trial.mode is ArenaMode.RIG
        self.lockstep = trial.timing is Timing.LOCKSTEP
        self.sim = (TrackedSimulation if self.rig else Simulation)(
            self.config, [trial.seed], self.spec)
        self.finished: Future = Future()
        n = self.config.robots.count
        self.robots = [names.robot_name(i + 1) for i in range(n)]
        self.tracked = rig.TrackedPoses(n)
        gated = wait_for_recorder and self.lockstep
        self.endpoints = Endpoints(self, self.robots, rig=self.rig,
                                   on_wheel_cmd=self._on_wheel_cmd,
                                   on_tracked_pose=self._on_tracked_pose,
                                   on_release=self._on_release,
                                   on_step_recorded=self._on_step_recorded if gated else None)
        self.recorder: RecorderBarrier | None = None
        if gated:
            self.recorder = RecorderBarrier(self.endpoints.step_topics(),
                                            timeout_s=trial.response_timeout_s)
            self.endpoints.on_send = self.recorder.count
        elif wait_for_recorder:
            self.get_logger().info("real time waits for no one, the recorder neither: it "
                                   "counts what it missed (colcos-bag info)")
        if wait_for_recorder and names.BAG_RECORDER_NODE not in wait_for:
            wait_for = (*wait_for, names.BAG_RECORDER_NODE)
        self.out = publish.StepPublisher(self.endpoints, self.spec, clock=self.lockstep,
                                         readings=not self.rig)

        self.commands = np.zeros((1, n, 2))
        self.answers = Lockstep(n, response_timeout_s=trial.response_timeout_s,
                                startup_timeout_s=trial.startup_timeout_s,
                                timing=trial.timing, check_stamps=not self.rig)
        self.barrier = startup.Barrier(created_at=time.monotonic(),
                                       startup_timeout_s=trial.startup_timeout_s,
                                       wait_for=wait_for,
                                       status_listeners=status_listeners, rig=self.rig)
        self.rejected: dict[str, int] = {}
        self.late_commands = 0
        self.poses_log = trajectory.Recorder()
        self.running = False
        self.started_at = 0.0
        self.status_due = status.Periodic(trial.status_period_s)
        self.progress_due = status.Periodic(trial.progress_period_s)
        source = "rig mode: tracked poses" if self.rig else f"{trial.sensing.value} sensing"
        self.get_logger().info(
            f"arena: {n} robots, seed {trial.seed}, {trial.timing.value}, {source}, "
            f"dt {self.config.dt} s, T_out {trial.t_out_s} s; waiting for robots")
        self._status(force=True)  # state "waiting" until every robot is there
        self.missing = list(self.robots)  # robots not there at the last start-up check
        self.startup_timer = self.create_timer(0.05, self._check_startup)
        self.add_on_set_parameters_callback(reject_changes)
        self.watchdog: Timer | None = None
        self.tick_timer: Timer | None = None
        self.pace_timer = self.create_timer(1.0, self._begin_step, autostart=False,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    # --- start-up barrier -------------------------------------------------------------
    def _check_startup(self) -> None:
        missing = self.endpoints.missing_robots(self.tracked.have())
        self.missing = missing
        unmatched = [] if missing else self.endpoints.unmatched(self.barrier.wait_for)
        absent = [] if missing else self.endpoints.absent_status_listeners(
            self.barrier.status_listeners)
        decision = self.barrier.check(time.monotonic(), missing, unmatched, absent)
        if decision.action is startup.Action.WAIT:
            return
        self.startup_timer.cancel()
        if decision.action is startup.Action.TIME_OUT:
            self.get_logger().error(decision.message)
            self._end(interrupted=False, stopped=decision.message, code=1)
            return
        if decision.action is startup.Action.START_UNMATCHED:
            self.get_logger().warning(decision.message)
        self._start()

    def _start(self) -> None:
        self.running = True
        self.started_at = time.monotonic()
        self.answers.start(self.started_at)
        self.get_logger().info("all robots present; trial starts")
        if isinstance(self.sim, TrackedSimulation):
            self.sim.place(self.tracked.poses.copy())
        self._record_poses()
        self._status(force=True)  # "running" at once: listeners date the start by it
        self._publish_readings()
        if self.lockstep:
            self.watchdog = self.create_timer(_WATCHDOG_S, self._check_deadline)
        else:
            self.tick_timer = self.create_timer(self.config.dt, self._on_tick)

    # --- the loop ---------------------------------------------------------------------
    def _begin_step(self) -> None:
        """Publish this step's readings now, or (paced) once its wall time is due."""
        self.pace_timer.cancel()
        wait_ns = pacing.wait_ns(self.started_at, self.sim.time_s, self.pace, time.monotonic())
        if wait_ns > 0:
            self.pace_timer.timer_period_ns = wait_ns
            self.pace_timer.reset()
        elif self.running and not self.finished.done():
            self._publish_readings()

    def _paused(self) -> bool:
        """Paced: the last step is over, the next one waits for its wall time."""
        return not self.pace_timer.is_canceled()

    def _publish_readings(self) -> None:
        """Step k's messages at t_k (sim time in lockstep, the node's clock in real time)."""
        stamp = self.sim.step * self.config.dt_ns if self.lockstep else (
            self.get_clock().now().nanoseconds)
        self.out.step(self.sim, stamp)
        self.answers.published(stamp, self.sim.responsive[0], time.monotonic())

    def _on_wheel_cmd(self, i: int, msg: JointState) -> None:
        if self.recorder is not None:
            self.recorder.count(self.endpoints.cmd_subs[i].topic_name)
        try:
            stamp, left, right = codec.decode_wheel_cmd(msg)
        except MessageFormatError as err:
            self._reject(err.kind, f"{self.robots[i]} {err}")
            self.commands[0, i] = 0.0  # keep the robot safe, and count it as its answer
            if self.running:
                self._answer(i)
            return
        if not self.running or self.finished.done() or self._paused():
            return  # nothing is awaited (paced: between steps; a hold-still command)
        now = time.monotonic()
        if not self.sim.responsive[0, i]:
            if not self.answers.rejoin(i, stamp, now):
                return  # a late answer of the lost one
            self.sim.mark_responsive(0, i)
            self.get_logger().warning(f"{self.robots[i]} answers again at t = "
                                      f"{self.answers.stamp / 1e9:.3f} s: rejoined where "
                                      "it stands")
        fit = self.answers.fit(stamp)
        if fit is Fit.LATE:
            self.late_commands += 1
        elif fit is Fit.WRONG:
            self._reject("wheel_cmd stamp", f"{self.robots[i]} wheel_cmd stamp {stamp} ns, "
                         f"expected {self.answers.stamp} ns (the reading it answers)")
            return
        self.commands[0, i] = (left, right)
        if fit is Fit.CURRENT:
            self.answers.heard(i, now)
            self._answer(i)

    def _on_tracked_pose(self, i: int, msg: PoseStamped) -> None:
        """Rig mode: keep the robot's latest pose and when it arrived (wall time)."""
        pose = codec.decode_pose(msg)
        problem = self.tracked.problem(pose, msg.header.frame_id)
        if problem is not None:
            self._reject("tracked_pose", f"{self.robots[i]} {problem}")
            return
        self.tracked.keep(i, pose, time.monotonic())

    def _answer(self, i: int) -> None:
        if self.answers.answer(i) and not self.finished.done():
            self._step_answered()

    def _step_answered(self) -> None:
        """Every robot answered (or was lost): the step is over, once the recorder (if
        waited for) has confirmed that it has every message of it."""
        if self._paused():
            return  # it is over already
        if not self._ask_recorder():
            self._finish_step()

    def _ask_recorder(self) -> bool:
        """Send the recorder this step's counts; True if the step now waits for it."""
        if self.recorder is None or self.endpoints.step_sent_pub is None:
            return False
        request = self.recorder.ask(time.monotonic())
        if request is None:
            return False
        self.endpoints.step_sent_pub.publish(step_barrier.request(request.counts,
                                                                  self.answers.stamp))
        return True

    def _on_step_recorded(self, msg: UInt64) -> None:
        assert self.recorder is not None
        was_lost = self.recorder.lost
        if self.recorder.confirm(int(msg.data)) and self.running and not self.finished.done():
            self._finish_step()
        if was_lost:
            self.get_logger().warning(f"the recorder confirms again at t = "
                                      f"{self.answers.stamp / 1e9:.3f} s: waited for again")

    def _check_recorder(self, now: float) -> bool:
        """While a request is out: send it again or give up on the recorder; True if the
        recorder was given up on (the step may go on)."""
        assert self.recorder is not None and self.recorder.request is not None
        request = self.recorder.request
        wait = self.recorder.check(now)
        if wait is Wait.RESEND and self.endpoints.step_sent_pub is not None:
            self.endpoints.step_sent_pub.publish(step_barrier.request(request.counts,
                                                                      self.answers.stamp))
        elif wait is Wait.LOSE:
            self.get_logger().error(
                f"the recorder did not confirm t = {self.answers.stamp / 1e9:.3f} s within "
                f"{self.recorder.timeout_s} s: no longer waited for (the bag may miss "
                "messages)")
            return True
        return False

    def _reject(self, kind: str, what: str) -> None:
        """Count a rejected message by kind; log the first of each kind."""
        if kind not in self.rejected:
            self.get_logger().warning(f"rejected {what}")
        self.rejected[kind] = self.rejected.get(kind, 0) + 1

    def _check_deadline(self) -> None:
        """Lockstep: resend first readings, and mark robots that stopped answering.

        A reading written just before the robot's subscriber matched our publisher is lost
        (volatile durability): only the first readings can be, and they are sent again.
        Once matched, the reliable QoS delivers every one; the robot answers each stamp
        once, so repeats are harmless.
        """
        if not self.running or self.finished.done():
            return
        now = time.monotonic()
        if self.recorder is not None and self.recorder.waiting:
            if self._check_recorder(now):
                self._finish_step()
            return
        deadline = self.answers.check(now)
        for i in deadline.resend:
            self.out.resend(i)
        for loss in deadline.lose:
            self.get_logger().error(
                f"{self.robots[loss.robot]} did not answer t = {self.answers.stamp / 1e9:.3f} "
                f"s within {loss.limit_s} s: marked unresponsive")
            self._lose(loss.robot)
        if deadline.complete:
            self._step_answered()

    def _lose(self, i: int) -> None:
        """Mark robot i unresponsive at this step and hold it still."""
        self.sim.mark_unresponsive(0, i)
        self.commands[0, i] = 0.0

    def _on_tick(self) -> None:
        """Real-time mode: apply each robot's latest command, whatever it answered."""
        if not self.running or self.finished.done():
            return
        limits = self.answers.limits_s()
        for i in self.answers.silent(time.monotonic(), self.sim.responsive[0]):
            self.get_logger().error(
                f"{self.robots[i]} sent no command for {limits[i]:g} s: marked unresponsive")
            self._lose(i)
        self._finish_step()

    def _finish_step(self) -> None:
        sim = self.sim
        sim.apply(self.commands.copy())
        sim.judge()
        self._status(force=bool(sim.finished[0]))
        if sim.finished[0]:
            self._end(interrupted=False)
            return
        if isinstance(sim, TrackedSimulation):
            was_lost = sim.pose_lost[0].copy()
            sim.track(self.tracked.poses.copy(), self.tracked.ages(time.monotonic()))
            warnings, infos = rig.changes(self.robots, was_lost, sim.pose_lost[0],
                                          self.config.trial.pose_timeout_s)
            for line in warnings:
                self.get_logger().warning(line)
            for line in infos:
                self.get_logger().info(line)
        else:
            sim.advance()
        self._record_poses()
        self._begin_step()

    def lost_robots(self) -> list[str]:
        """Rig mode: robots whose tracked pose is stale now."""
        if isinstance(self.sim, TrackedSimulation):
            return rig.lost_robots(self.robots, self.sim.pose_lost[0])
        return []

    def _record_poses(self) -> None:
        self.poses_log.add(self.sim.time_s, self.sim.poses[0], self.sim.released[0])

    def _on_release(self, i: int, _request: Trigger.Request,
                    response: Trigger.Response) -> Trigger.Response:
        ok, reason = self.sim.release(0, i)
        response.success = ok
        response.message = reason
        line = f"{self.robots[i]} release at t = {self.sim.time_s:.1f} s: {reason}"
        if ok:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)
        return response

    # --- status and the end -----------------------------------------------------------
    def _rtf(self) -> float:
        wall = time.monotonic() - self.started_at if self.started_at else 0.0
        return status.real_time_factor(self.sim.time_s, wall)

    def _status(self, force: bool = False) -> None:
        sim = self.sim
        if not self.status_due.due(sim.time_s, force):
            return
        lost = self.lost_robots()
        values = status.values(sim, running=self.running, real_time_factor=self._rtf(),
                               late_commands=self.late_commands,
                               rejected=sum(self.rejected.values()),
                               lost=lost if self.rig else None)
        self.endpoints.send(self.endpoints.status_pub, publish.status_array(
            values, warn=status.warns(sim, lost), hardware_id=self.config.trial.mode.value,
            stamp=self.answers.stamp))
        if self.progress_due.due(sim.time_s, force):
            self.get_logger().info(status.progress_line(sim, self._rtf()))

    def _end(self, interrupted: bool, stopped: str | None = None, code: int = 0) -> None:
        """Write the run's result: a refereed or interrupted trial, or (``stopped``: why)
        one that never began; in start-up with the robots that were there."""
        if self.finished.done():
            return
        wall = time.monotonic() - self.started_at if self.started_at else 0.0
        self._record_poses()  # the final state, with releases made during the last step
        in_startup = not self.running
        for line in records.write(
                self.sim, self.poses_log.trajectory(), self.out_dir, robots=self.robots,
                interrupted=interrupted, wall_s=wall, real_time_factor=self._rtf(),
                late_commands=self.late_commands, resent_readings=self.answers.resends,
                rejected=self.rejected, phase="start-up" if in_startup else "trial",
                stopped=stopped,
                present=[r for r in self.robots if r not in self.missing] if in_startup
                else None):
            self.get_logger().info(line)
        self.finished.set_result(code)

    def linger(self, executor: Executor, seconds: float) -> None:
        """Keep serving (late release calls are refused: the trial is over) for a moment,
        and until the recorder (if waited for) confirms the trial's last messages."""
        deadline = time.monotonic() + seconds
        if self.running:
            self._ask_recorder()
        while True:
            now = time.monotonic()
            if self.recorder is not None and self.recorder.waiting:
                self._check_recorder(now)
            elif now >= deadline:
                return
            executor.spin_once(timeout_sec=0.05)

    def interrupt(self) -> None:
        """Record an interruption (Ctrl-C, SIGTERM) in the trial or in start-up; a trial
        that has ended keeps its result."""
        if not self.finished.done():
            self._end(interrupted=True)
        self.get_logger().warning("interrupted")
