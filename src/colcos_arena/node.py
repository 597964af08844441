"""``colcos-arena``: the screen and the PC of the rig, simulated (ROS adapter of ``sim``).

Publishes /clock, the pheromone image, every robot's readings and tracked pose, serves the
robots' release requests, referees the trial and writes result.json. See docs/interfaces.md.
In rig mode (``trial.mode: rig``) it takes the poses from a tracker's
``/<robot>/tracked_pose`` and publishes no readings (the real robots sense for themselves).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger

from colcos_interfaces_py import world as world_config
from colcos_arena import result, trajectory
from colcos_interfaces_py.world import ArenaMode, Timing, WorldConfig
from colcos_arena.tracked import TrackedSimulation
from colcos_arena.trial import Simulation
from colcos_interfaces_py import codec, names
from colcos_runtime import qos, rosmain
from colcos_interfaces_py.errors import ConfigError, InterfaceError, MessageFormatError
from colcos_runtime.parameters import (
    Knob,
    declare_knobs,
    refuse_unknown_parameters,
    reject_changes,
)
from colcos_interfaces_py.spec import DEFAULT_SPEC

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
_RESEND_S = 0.25  # lockstep: unanswered readings are sent again this often
_LISTENER_GRACE_S = 3.0  # start-up: how long to wait for other listeners to be matched
_INTERRUPTED = 130
_LINGER_S = 0.3  # after the end: let the last responses and the final status go out


class ArenaNode(Node):
    """The arena of one trial, lockstep or real-time."""

    def __init__(self, config: WorldConfig, out_dir: Path,
                 wait_for: tuple[str, ...] = ()) -> None:
        super().__init__(names.ARENA_NODE)
        self.config = world_config.with_overrides(config, declare_knobs(self, config, KNOBS))
        self.out_dir = Path(self.declare_parameter("out_dir", str(out_dir), ParameterDescriptor(
            name="out_dir", type=ParameterType.PARAMETER_STRING, read_only=True,
            description="run directory for result.json and trajectory.csv (--out)")).value)
        refuse_unknown_parameters(self)
        self.spec = DEFAULT_SPEC
        self.rig = self.config.trial.mode is ArenaMode.RIG
        self.sim = (TrackedSimulation if self.rig else Simulation)(
            self.config, [self.config.trial.seed], self.spec)
        self.finished: Future = Future()
        n = self.config.robots.count
        self.robots = [names.robot_name(i + 1) for i in range(n)]
        # Rig mode: each robot's latest tracked pose and the wall time it arrived.
        self.tracked = np.full((1, n, 3), np.nan)
        self.tracked_at = np.full(n, -np.inf)
        self.clock_pub = self.create_publisher(Clock, names.CLOCK, qos.CLOCK_QOS)
        self.image_pub = self.create_publisher(Image, names.PHEROMONE_IMAGE,
                                               qos.PHEROMONE_IMAGE_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, names.ARENA_STATUS,
                                                qos.STATUS_QOS)
        sims = [] if self.rig else self.robots  # rig: the robots and the tracker publish these
        self.colour_pubs = [self.create_publisher(
            Image, names.robot_topic(r, names.COLOUR_SENSORS), qos.SENSOR_QOS,
            event_callbacks=qos.QUIET_PUBLISHER) for r in sims]
        self.prox_pubs = [self.create_publisher(
            LaserScan, names.robot_topic(r, names.PROXIMITY), qos.SENSOR_QOS,
            event_callbacks=qos.QUIET_PUBLISHER) for r in sims]
        self.pose_pubs = [self.create_publisher(
            PoseStamped, names.robot_topic(r, names.TRACKED_POSE), qos.POSE_QOS,
            event_callbacks=qos.QUIET_PUBLISHER) for r in sims]
        self.pose_subs = [self.create_subscription(
            PoseStamped, names.robot_topic(r, names.TRACKED_POSE),
            lambda msg, i=i: self._on_tracked_pose(i, msg), qos.POSE_QOS)
            for i, r in enumerate(self.robots if self.rig else [])]
        self.cmd_subs = [self.create_subscription(
            JointState, names.robot_topic(r, names.WHEEL_CMD),
            lambda msg, i=i: self._on_wheel_cmd(i, msg), qos.COMMAND_QOS,
            event_callbacks=qos.QUIET_SUBSCRIPTION) for i, r in enumerate(self.robots)]
        self.release_srvs = [self.create_service(
            Trigger, names.robot_topic(r, names.RELEASE_PHEROMONE),
            lambda req, resp, i=i: self._on_release(i, resp))
            for i, r in enumerate(self.robots)]

        self.commands = np.zeros((1, n, 2))
        self.answered = np.zeros(n, dtype=bool)
        self.sent: list[Any] = [None] * n  # this step's (colour, proximity) per robot
        self.resent = 0  # times this step's readings were sent again
        self.resends = 0  # readings sent again over the whole trial
        self.ever_answered = np.zeros(n, dtype=bool)
        self.lost_stamp = np.full(n, -1, dtype=np.int64)  # stamp of the reading it missed
        self.robots_ready_at = 0.0
        self.wait_for = wait_for  # nodes that must listen to everything before the start
        self.last_command_at = np.zeros(n)  # wall time of each robot's last good command
        self.stamp = 0
        self.image_version = -1
        self.rejected: dict[str, int] = {}
        self.late_commands = 0
        self.poses_log = trajectory.Recorder()
        self.running = False
        self.published_at = 0.0
        self.started_at = 0.0
        self.next_status_s = 0.0
        self.next_progress_s = 0.0
        self.wall_start = time.monotonic()
        source = ("rig mode: tracked poses" if self.rig
                  else f"{self.config.trial.sensing.value} sensing")
        self.get_logger().info(
            f"arena: {n} robots, seed {self.config.trial.seed}, "
            f"{self.config.trial.timing.value}, {source}, "
            f"dt {self.config.dt} s, T_out {self.config.trial.t_out_s} s; waiting for robots")
        self._status(force=True)  # state "waiting" until every robot is there
        self.startup_timer = self.create_timer(0.05, self._check_startup)
        self.add_on_set_parameters_callback(reject_changes)
        self.watchdog = None
        self.tick_timer = None

    # --- start-up barrier -------------------------------------------------------------
    def missing_robots(self) -> list[str]:
        """Robots not ready: the node publishing the robot's wheel_cmd must subscribe to its
        colour_sensors and proximity (other listeners, e.g. a recorder, do not count).

        Rig mode: robots without a wheel_cmd publisher or without a tracked pose yet.
        """
        if self.rig:
            return [r for i, r in enumerate(self.robots)
                    if self.cmd_subs[i].get_publisher_count() < 1
                    or not np.isfinite(self.tracked_at[i])]
        return [r for i, r in enumerate(self.robots)
                if not self._commander_listens(i, self.colour_pubs[i])
                or not self._commander_listens(i, self.prox_pubs[i])]

    def _commander_listens(self, i: int, pub: Any) -> bool:
        """A node publishing robot i's wheel_cmd subscribes to ``pub`` (not just any
        listener, e.g. a bag recorder), and ``pub`` has matched every listed subscriber."""
        commanders = {(e.node_name, e.node_namespace) for e in
                      self.get_publishers_info_by_topic(self.cmd_subs[i].topic_name)}
        listeners = self.get_subscriptions_info_by_topic(pub.topic_name)
        return (any((e.node_name, e.node_namespace) in commanders for e in listeners)
                and pub.get_subscription_count() >= len(listeners))

    def _unmatched_listeners(self) -> list[str]:
        """Topics of ours with a listener in the graph that our publisher has not matched
        yet (e.g. a recorder still in discovery: it would miss the first messages), or
        without a subscription of every ``--wait-for-listener`` node."""
        pubs = [self.clock_pub, self.image_pub, self.status_pub, *self.pose_pubs,
                *self.colour_pubs, *self.prox_pubs]
        unmatched = []
        for pub in pubs:
            listeners = self.get_subscriptions_info_by_topic(pub.topic_name)
            present = {e.node_name for e in listeners}
            if pub.get_subscription_count() < len(listeners) or not present.issuperset(
                    self.wait_for):
                unmatched.append(pub.topic_name)
        return unmatched

    def _check_startup(self) -> None:
        missing = self.missing_robots()
        if not missing:
            if not self.robots_ready_at:
                self.robots_ready_at = time.monotonic()
            unmatched = self._unmatched_listeners()
            grace = self.config.trial.startup_timeout_s if self.wait_for else _LISTENER_GRACE_S
            if unmatched and time.monotonic() - self.robots_ready_at < grace:
                return  # a moment for other listeners' discovery, so they miss nothing
            if unmatched:
                self.get_logger().warning(f"starting although listeners of {unmatched[0]} "
                                          f"(and {len(unmatched) - 1} more topics) are not "
                                          "matched: they may miss the first messages")
            self.startup_timer.cancel()
            self._start()
            return
        if time.monotonic() - self.wall_start > self.config.trial.startup_timeout_s:
            self.startup_timer.cancel()
            self.get_logger().error(
                f"start-up timeout after {self.config.trial.startup_timeout_s} s: "
                f"missing robots {', '.join(missing)} ("
                + ("no wheel_cmd publisher or no tracked_pose yet" if self.rig else
                   "no matching colour_sensors/proximity subscription or wheel_cmd publisher")
                + ")")
            self.finished.set_result(1)

    def _start(self) -> None:
        self.running = True
        self.started_at = time.monotonic()
        self.last_command_at[:] = self.started_at
        self.get_logger().info("all robots present; trial starts")
        if self.rig:
            self.sim.place(self.tracked.copy())
        self._record_poses()
        self._publish_readings()
        if self.config.trial.timing is Timing.LOCKSTEP:
            self.watchdog = self.create_timer(_WATCHDOG_S, self._check_deadline)
        else:
            self.tick_timer = self.create_timer(self.config.dt, self._on_tick)

    # --- the loop ---------------------------------------------------------------------
    def _stamp_now(self) -> int:
        if self.config.trial.timing is Timing.LOCKSTEP:
            return self.sim.step * self.config.dt_ns
        return self.get_clock().now().nanoseconds

    def _publish_readings(self) -> None:
        """/clock, the image if it changed, then every robot's readings and pose at t_k."""
        self.stamp = self._stamp_now()
        stamp_msg = codec.time_msg(self.stamp)
        if self.config.trial.timing is Timing.LOCKSTEP:
            self.clock_pub.publish(Clock(clock=stamp_msg))
        if self.image_version != self.sim.field_version:
            self.image_version = self.sim.field_version
            self.image_pub.publish(codec.encode_rgb_image(self.sim.image(0), self.stamp))
        if self.rig:  # the real robots sense for themselves; the tracker publishes poses
            self.published_at = time.monotonic()
            return
        raw, ranges = self.sim.readings()
        # Robots marked unresponsive get readings too (not waited for): a restarted process
        # that answers one rejoins (_on_wheel_cmd).
        self.answered[:] = ~self.sim.responsive[0]
        for i, robot in enumerate(self.robots):
            if self.pose_pubs[i].get_subscription_count():  # volatile: no one would get it
                x, y, heading = self.sim.poses[0, i]
                self.pose_pubs[i].publish(codec.encode_pose(x, y, heading, self.stamp))
            self.sent[i] = (codec.encode_colour_sensors(raw[0, i], self.stamp, robot),
                            codec.encode_proximity(ranges[0, i], self.stamp, robot, self.spec))
            self.colour_pubs[i].publish(self.sent[i][0])
            self.prox_pubs[i].publish(self.sent[i][1])
        self.resent = 0
        self.published_at = time.monotonic()

    def _on_wheel_cmd(self, i: int, msg: JointState) -> None:
        try:
            stamp, left, right = codec.decode_wheel_cmd(msg)
        except MessageFormatError as err:
            self._reject(err.kind, f"{self.robots[i]} {err}")
            self.commands[0, i] = 0.0  # keep the robot safe, and count it as its answer
            if self.running and self.config.trial.timing is Timing.LOCKSTEP:
                self._answer(i)
            return
        if not self.running or self.finished.done():
            return
        if not self.sim.responsive[0, i]:
            # An answer to a reading sent after the robot was lost: it is back (a restarted
            # process, or one that was only slow). A late answer of the lost one is dropped.
            if not self.rig and stamp <= self.lost_stamp[i]:
                return
            self.sim.mark_responsive(0, i)
            self.last_command_at[i] = time.monotonic()
            self.get_logger().warning(f"{self.robots[i]} answers again at t = "
                                      f"{self.stamp / 1e9:.3f} s: rejoined where it stands")
        if stamp != self.stamp and not self.rig:  # rig: readings are the robots' own
            if self.config.trial.timing is Timing.REALTIME and stamp < self.stamp:
                self.late_commands += 1
                self.commands[0, i] = (left, right)
            else:
                self._reject("wheel_cmd stamp", f"{self.robots[i]} wheel_cmd stamp {stamp} ns, "
                             f"expected {self.stamp} ns (the reading it answers)")
            return
        self.commands[0, i] = (left, right)
        self.last_command_at[i] = time.monotonic()
        if self.config.trial.timing is Timing.LOCKSTEP:
            self._answer(i)

    def _on_tracked_pose(self, i: int, msg: PoseStamped) -> None:
        """Rig mode: keep the robot's latest pose and when it arrived (wall time)."""
        pose = codec.decode_pose(msg)
        if msg.header.frame_id != names.ARENA_FRAME or not np.isfinite(pose).all():
            self._reject("tracked_pose", f"{self.robots[i]} tracked_pose {pose} in frame "
                         f"{msg.header.frame_id!r}, expected finite values in "
                         f"{names.ARENA_FRAME!r}")
            return
        self.tracked[0, i] = pose
        self.tracked_at[i] = time.monotonic()

    def _resend(self) -> None:
        """Publish this step's readings again to robots that have never answered yet.

        A reading written just before the robot's subscriber matched our publisher is lost
        (volatile durability): only the first readings can be. Once matched, the reliable
        QoS delivers every one. The robot answers each stamp once, so repeats are harmless.
        """
        self.resent += 1
        for i in np.flatnonzero(~self.answered & ~self.ever_answered):
            colour, proximity = self.sent[i]
            self.colour_pubs[i].publish(colour)
            self.prox_pubs[i].publish(proximity)
            self.resends += 1

    def _answer(self, i: int) -> None:
        self.answered[i] = True
        self.ever_answered[i] = True
        if self.answered.all() and not self.finished.done():
            self._finish_step()

    def _reject(self, kind: str, what: str) -> None:
        """Count a rejected message by kind; log the first of each kind."""
        if kind not in self.rejected:
            self.get_logger().warning(f"rejected {what}")
        self.rejected[kind] = self.rejected.get(kind, 0) + 1

    def _check_deadline(self) -> None:
        """Lockstep: resend first readings, and mark robots that stopped answering.

        A robot that answered before has ``response_timeout_s`` for each reading; one that
        has never answered (its subscriber may still be matching) has ``startup_timeout_s``.
        """
        if not self.running or self.finished.done():
            return
        waited = time.monotonic() - self.published_at
        first = ~self.answered & ~self.ever_answered
        if first.any() and waited >= (self.resent + 1) * _RESEND_S:
            self._resend()
        trial = self.config.trial
        if waited <= trial.response_timeout_s:
            return
        lost = ~self.answered & (self.ever_answered | (waited > trial.startup_timeout_s))
        for i in np.flatnonzero(lost):
            limit = trial.response_timeout_s if self.ever_answered[i] else trial.startup_timeout_s
            self.get_logger().error(
                f"{self.robots[i]} did not answer t = {self.stamp / 1e9:.3f} s within "
                f"{limit} s: marked unresponsive")
            self._lose(int(i))
            self.answered[i] = True
        if self.answered.all():
            self._finish_step()

    def _lose(self, i: int) -> None:
        """Mark robot i unresponsive at this step and hold it still."""
        self.sim.mark_unresponsive(0, i)
        self.lost_stamp[i] = self.stamp
        self.commands[0, i] = 0.0

    def _on_tick(self) -> None:
        """Real-time mode: apply each robot's latest command, whatever it answered."""
        if not self.running or self.finished.done():
            return
        silent = time.monotonic() - self.last_command_at > self.config.trial.response_timeout_s
        for i in np.flatnonzero(silent & self.sim.responsive[0]):
            self.get_logger().error(
                f"{self.robots[i]} sent no command for {self.config.trial.response_timeout_s} "
                "s: marked unresponsive")
            self._lose(int(i))
        self._finish_step()

    def _finish_step(self) -> None:
        sim = self.sim
        sim.apply(self.commands.copy())
        sim.judge()
        self._status(force=bool(sim.finished[0]))
        if sim.finished[0]:
            self._end(interrupted=False)
            return
        if self.rig:
            was_lost = sim.pose_lost[0].copy()
            sim.track(self.tracked.copy(), (time.monotonic() - self.tracked_at)[None])
            self._log_tracking(was_lost, sim.pose_lost[0])
        else:
            sim.advance()
        self._record_poses()
        self._publish_readings()

    def _log_tracking(self, was_lost: np.ndarray, lost: np.ndarray) -> None:
        for i in np.flatnonzero(lost & ~was_lost):
            self.get_logger().warning(f"{self.robots[i]} lost: no tracked pose for "
                                      f"{self.config.trial.pose_timeout_s} s")
        for i in np.flatnonzero(was_lost & ~lost):
            self.get_logger().info(f"{self.robots[i]} tracked again")

    def lost_robots(self) -> list[str]:
        """Rig mode: robots whose tracked pose is stale now."""
        return [self.robots[i] for i in np.flatnonzero(self.sim.pose_lost[0])] if self.rig else []

    def _record_poses(self) -> None:
        self.poses_log.add(self.sim.time_s, self.sim.poses[0], self.sim.released[0])

    def _on_release(self, i: int, response: Trigger.Response) -> Trigger.Response:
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
        return self.sim.time_s / wall if wall > 0 else 0.0

    def _status(self, force: bool = False) -> None:
        sim = self.sim
        if not force and sim.time_s + 1e-9 < self.next_status_s:
            return
        self.next_status_s = sim.time_s + self.config.trial.status_period_s
        n = self.config.robots.count
        done = int(sim.done[0].sum())
        goals = int((sim.assigned()[0] >= 0).sum())
        state = ("finished" if sim.finished[0] else "running") if self.running else "waiting"
        values = {
            "state": state, "sim_time_s": f"{sim.time_s:.3f}", "step": str(sim.step),
            "robots_done": f"{done}/{n}", "goals_occupied": f"{goals}/{sim.goals.shape[1]}",
            "unresponsive": str(int((~sim.responsive[0]).sum())),
            "real_time_factor": f"{self._rtf():.2f}", "late_commands": str(self.late_commands),
            "rejected_messages": str(sum(self.rejected.values())),
        }
        lost = self.lost_robots()
        if self.rig:
            values["lost"] = ", ".join(lost)
        if sim.finished[0]:
            values["success"] = str(bool(sim.success[0])).lower()
            values["reason"] = sim.verdict(0).reason
        warn = (~sim.responsive[0]).any() or lost
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name="colcos arena", message=state, hardware_id=self.config.trial.mode.value,
            values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array_msg = DiagnosticArray(status=[status])
        array_msg.header.stamp = codec.time_msg(self.stamp)
        self.status_pub.publish(array_msg)
        if not force and sim.time_s + 1e-9 < self.next_progress_s:
            return
        self.next_progress_s = sim.time_s + self.config.trial.progress_period_s
        word = "released" if self.config.repellent.enabled else "stopped"
        self.get_logger().info(
            f"t = {sim.time_s:7.1f} s  {word} {done}/{n}  goals {goals}/{sim.goals.shape[1]}  "
            f"real-time factor {self._rtf():6.1f}x")

    def _end(self, interrupted: bool) -> None:
        if self.finished.done():
            return
        wall = time.monotonic() - self.started_at if self.started_at else 0.0
        record = result.trial_record(self.sim, 0, interrupted=interrupted, extra={
            "wall_time_s": round(wall, 3), "real_time_factor": round(self._rtf(), 3),
            "late_commands": self.late_commands, "resent_readings": self.resends,
            "rejected_messages": dict(sorted(self.rejected.items())),
            **(self._tracking_record() if self.rig else {}),
        })
        path = result.write(record, self.out_dir)
        self._record_poses()  # the final state, with releases made during the last step
        trajectory.write(self.poses_log.trajectory(), self.out_dir)
        for line in result.summary_lines(record):
            self.get_logger().info(line)
        self.get_logger().info(f"wrote {path}")
        self.finished.set_result(0)

    def _tracking_record(self) -> dict[str, Any]:
        """result.json fields of rig mode: which robots' tracked poses were lost, and when."""
        sim = self.sim
        dt = self.config.dt
        return {"tracking": {
            "pose_timeout_s": self.config.trial.pose_timeout_s,
            "lost": self.lost_robots(),
            "robots": [{"name": r, "lost": bool(sim.pose_lost[0, i]),
                        "lost_since_s": (round(float(sim.pose_lost_step[0, i]) * dt, 9)
                                         if sim.pose_lost_step[0, i] >= 0 else None),
                        "times_lost": int(sim.losses[0, i])}
                       for i, r in enumerate(self.robots)]}}

    def linger(self, executor: Executor, seconds: float) -> None:
        """Keep serving (late release calls are refused: the trial is over) for a moment."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)

    def interrupt(self) -> None:
        """Record an interrupted trial (Ctrl-C, SIGTERM) if it had started."""
        if self.running and not self.finished.done():
            self._end(interrupted=True)
        self.get_logger().warning("interrupted")


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="colcos-arena", description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="world YAML (default: the paper's world)")
    parser.add_argument("--out", type=Path, default=Path("."), help="run directory for "
                        "result.json (default: current directory)")
    parser.add_argument("--check", action="store_true", help="validate the configuration, "
                        "print the robot count, seed and timing, and exit")
    parser.add_argument("--save-config", type=Path, metavar="FILE", help="write the world "
                        "as configured (the YAML file with every --set applied, every key "
                        "written out) to FILE; the robots read the same file")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a world key, e.g. --set trial.seed=3 (YAML value)")
    parser.add_argument("--wait-for-listener", action="append", default=[], metavar="NODE",
                        help="do not start the trial before node NODE (e.g. a recorder) "
                        "subscribes to every topic the arena publishes (repeatable)")
    return parser.parse_args(argv)


def _overrides(pairs: list[str]) -> dict[str, Any]:
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise ConfigError(f"--set {pair!r}: expected KEY=VALUE")
        out[key.strip()] = yaml.safe_load(value)
    return out


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    args = _parse(remove_ros_args(argv)[1:])
    try:
        config = world_config.load(args.config, _overrides(args.set))
    except InterfaceError as err:
        print(f"colcos-arena: {err}", file=sys.stderr)
        return 2
    if args.save_config is not None:
        try:
            world_config.save(config, args.save_config)
        except InterfaceError as err:
            print(f"colcos-arena: {err}", file=sys.stderr)
            return 2
    if args.check:
        print(f"robots {config.robots.count}\nseed {config.trial.seed}\n"
              f"timing {config.trial.timing.value}")
        return 0
    rosmain.init(argv)
    node = None
    code = 1
    interrupted = False
    try:
        node = ArenaNode(config, args.out, tuple(args.wait_for_listener))
        executor = rosmain.executor_for(node)
        executor.spin_until_future_complete(node.finished)
        interrupted = not node.finished.done()  # the context was shut down by a signal
        if not interrupted:
            node.linger(executor, _LINGER_S)
    except InterfaceError as err:
        print(f"colcos-arena: {err}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    except Exception:
        if rclpy.ok():
            raise  # a real crash: exit 1 with the traceback, no result.json
        interrupted = True  # a signal shut the context down under a running callback
    finally:
        if node is not None:
            if interrupted:  # SIGINT / SIGTERM: record what happened so far
                node.interrupt()
                code = _INTERRUPTED
            elif node.finished.done():
                code = node.finished.result()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
