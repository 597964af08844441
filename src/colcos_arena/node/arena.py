"""The arena node: the screen and the PC of the rig, simulated (ROS adapter of the trial).

Publishes /clock, the pheromone image, every robot's readings and tracked pose, serves the
robots' release requests, referees the trial and writes result.json. See docs/interfaces.md.
In rig mode (``trial.mode: rig``) it takes the poses from a tracker's
``/<robot>/tracked_pose`` and publishes no readings (the real robots sense for themselves).
The trial itself runs in ``colcos_arena.node.loop``; the node turns its callbacks and timers
into the loop's events and the loop's effects into messages, timers, files and log lines.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64
from std_srvs.srv import Trigger

from colcos_arena.node import knobs, publish, result_files
from colcos_arena.node.effects import (AskRecorder, Effect, End, Level, Log, Phase, Publish,
                                       Resend, SendStatus, Ticks, WakeIn, WriteResult)
from colcos_arena.node.endpoints import Endpoints
from colcos_arena.node.loop import Loop
from colcos_interfaces_py import codec, names, release
from colcos_interfaces_py.errors import InterfaceError, MessageFormatError
from colcos_interfaces_py.world import Timing, WorldConfig
from colcos_runtime import step_barrier
from colcos_runtime.parameters import reject_changes

LINGER_S = 0.3  # after the end: let the last responses and the final status go out


class ArenaNode(Node):
    """The arena of one trial, lockstep or real-time.

    ``wait_for``: nodes that must listen to every topic we publish before the trial starts;
    ``status_listeners``: nodes that must listen to ``/arena/status`` before it starts (in rig
    mode the serial bridge, which passes readings and commands only while the trial runs;
    without them the start-up times out);
    ``wait_for_recorder``: in lockstep, a step is over only once the recorder has every
    message of it (``colcos_arena.node.step_barrier``); ``pace``: lockstep at most that many
    times real time (0: as fast as the robots answer; ``colcos_arena.node.pacing``).
    """

    def __init__(self, config: WorldConfig, out_dir: Path, wait_for: tuple[str, ...] = (),
                 wait_for_recorder: bool = False, pace: float = 0.0,
                 status_listeners: tuple[str, ...] = ()) -> None:
        super().__init__(names.ARENA_NODE)
        self.config, run = knobs.declare(self, config, knobs.ArenaRun(
            out_dir=str(out_dir), pace=float(pace)))
        self.out_dir = Path(run.out_dir)
        self.loop = Loop(self.config, created_at=time.monotonic(), wait_for=wait_for,
                         status_listeners=status_listeners,
                         wait_for_recorder=wait_for_recorder, pace=run.pace)
        rig = self.loop.trial.rig is not None
        self.endpoints = Endpoints(
            self, self.loop.robots, rig=rig, on_wheel_cmd=self._on_wheel_cmd,
            on_tracked_pose=self._on_tracked_pose, on_release=self._on_release,
            on_step_recorded=self._on_step_recorded if self.loop.gated else None)
        self.cmd_topics = [sub.topic_name for sub in self.endpoints.cmd_subs]
        if self.loop.gated:
            self.loop.join_recorder(self.endpoints.step_topics())
            self.endpoints.on_send = self.loop.counted
        self.out = publish.StepPublisher(self.endpoints, self.loop.trial.sim.spec,
                                         clock=self.config.trial.timing is Timing.LOCKSTEP,
                                         readings=not rig)
        self.finished: Future = Future()
        self.ticks: Timer | None = None
        self.pace_timer = self.create_timer(1.0, self._on_wake, autostart=False,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._do(self.loop.opening(time.monotonic()))  # state "waiting" until the start
        self.startup_timer = self.create_timer(0.05, self._check_startup)
        self.add_on_set_parameters_callback(reject_changes)

    # --- events for the loop ----------------------------------------------------------
    def _check_startup(self) -> None:
        """A look at the graph for the start-up barrier."""
        barrier = self.loop.startup
        missing = self.endpoints.missing_robots(self.loop.trial.tracked.have())
        unmatched = [] if missing else self.endpoints.unmatched(barrier.wait_for)
        absent = [] if missing else self.endpoints.absent_status_listeners(
            barrier.status_listeners)
        self._do(self.loop.check_startup(time.monotonic(), missing, unmatched, absent,
                                         clock_ns=self._clock_ns()))
        if self.loop.phase is not Phase.STARTING:
            self.startup_timer.cancel()

    def _on_tick(self) -> None:
        self._do(self.loop.tick(time.monotonic(), clock_ns=self._clock_ns()))

    def _on_wake(self) -> None:
        self.pace_timer.cancel()
        self._do(self.loop.wake(time.monotonic()))

    def _on_wheel_cmd(self, i: int, msg: JointState) -> None:
        if self.loop.gated:  # the step barrier counts what the recorder must have
            self.loop.counted(self.cmd_topics[i])
        now = time.monotonic()
        try:
            stamp, left, right = codec.decode_wheel_cmd(msg)
        except MessageFormatError as err:
            self._do(self.loop.bad_command(i, err, now))
            return
        self._do(self.loop.command(i, now, stamp, left, right))

    def _on_tracked_pose(self, i: int, msg: PoseStamped) -> None:
        """Rig mode: the robot's latest pose and when it arrived (wall time)."""
        self._do(self.loop.tracked_pose(i, codec.decode_pose(msg), msg.header.frame_id,
                                        time.monotonic()))

    def _on_release(self, i: int, _request: Trigger.Request,
                    response: Trigger.Response) -> Trigger.Response:
        refusal, effects = self.loop.release(i)
        response.success = refusal is None
        response.message = release.message(refusal)
        self._do(effects)
        return response

    def _on_step_recorded(self, msg: UInt64) -> None:
        self._do(self.loop.recorded(int(msg.data), time.monotonic()))

    def _clock_ns(self) -> int:
        """The node's clock: a real-time step's stamp."""
        return int(self.get_clock().now().nanoseconds)

    # --- the loop's effects -----------------------------------------------------------
    def _do(self, effects: Iterable[Effect]) -> None:
        for effect in effects:
            match effect:
                case Log(level=level, line=line):
                    self._log(level, line)
                case Publish(stamp=stamp):
                    self.out.step(self.loop.trial, stamp)
                case Resend(robot=robot):
                    self.out.resend(robot)
                case AskRecorder(counts=counts, stamp=stamp):
                    assert self.endpoints.step_sent_pub is not None  # the recorder is gated
                    self.endpoints.step_sent_pub.publish(step_barrier.request(counts, stamp))
                case SendStatus(values=values, warn=warn, stamp=stamp):
                    self.endpoints.send(self.endpoints.status_pub, publish.status_array(
                        dict(values), warn=warn, hardware_id=self.config.trial.mode.value,
                        stamp=stamp))
                case Ticks(period_s=period_s):
                    self.ticks = self.create_timer(period_s, self._on_tick)
                case WakeIn(ns=ns):
                    self.pace_timer.timer_period_ns = ns
                    self.pace_timer.reset()
                case WriteResult():
                    for line in result_files.write(self.loop.trial, self.out_dir, effect):
                        self._log(Level.INFO, line)
                case End(code=code):
                    self.finished.set_result(code)

    def _log(self, level: Level, line: str) -> None:
        logger = self.get_logger()
        if level is Level.ERROR:
            logger.error(line)
        elif level is Level.WARNING:
            logger.warning(line)
        else:
            logger.info(line)

    # --- the process ------------------------------------------------------------------
    def run(self, executor: Executor) -> int:
        """Spin until the trial ends, linger; the exit code of its end (0 refereed, 1
        start-up timeout).

        Raises:
            ExternalShutdownException: a signal shut the context down first (or under a
                running callback, whatever that callback then raised).
        """
        try:
            executor.spin_until_future_complete(self.finished)
            if not self.finished.done():
                raise ExternalShutdownException()
            self.linger(executor, LINGER_S)
        except (InterfaceError, ExternalShutdownException):
            raise
        except Exception as err:
            if rclpy.ok():
                raise  # a real crash: exit 1 with the traceback, no result.json
            raise ExternalShutdownException() from err
        return int(self.finished.result())

    def linger(self, executor: Executor, seconds: float) -> None:
        """Keep serving (late release calls are refused: the trial is over) for a moment,
        and until the recorder (if waited for) confirms the trial's last messages."""
        deadline = time.monotonic() + seconds
        self._do(self.loop.linger(time.monotonic()))
        while self.loop.awaits_recorder or time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)

    def interrupt(self) -> None:
        """Record an interruption (Ctrl-C, SIGTERM) in the trial or in start-up; a trial
        that has ended keeps its result."""
        self._do(self.loop.interrupt(time.monotonic()))
