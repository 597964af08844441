"""``colcos-twin``'s node: the emulated physical world of a rehearsal, in real time.

Every ``1 / physics_rate_hz`` s (wall clock) it reads the bytes the serial bridge wrote to
its pseudo-terminal (the radio dongle), lets the radio deliver what has arrived, drives the
bodies with the wheel speeds the robots' firmware runs, and writes the telemetry due: each
robot's colour sensors read from the frame the display shows (``names.DISPLAY_SURFACE``) and
its IR from the other bodies and the walls. Every ``1 / camera.rate_hz`` s it films the
displayed frame with the bodies on it and publishes the frame (a monochrome camera's, mono8:
a third of the rendering) on the camera topic the tracker reads, and the bodies' true poses,
stamped alike, on ``names.TWIN_TRUTH``. A frame is stamped when it is exposed (the bodies'
poses of that moment) and rendered on a thread of its own, as a camera exposes and reads out
beside the computer: physics, radio and the tracked poses the twin measures go on meanwhile.
A frame that comes due while the last one is still rendering is skipped and counted.

A robot is on the screen (filmed) from its first telemetry request on: it is placed and
switched on after the tracker's calibration, which needs the corner markers in view.
Faults (hidden markers, silent radios) count from the trial's start, which the twin takes
from ``/arena/status``. It also measures the rehearsal (``measure.py``): each tracked pose
against the truth of its frame, the camera-to-pose latency, the time from a robot's
telemetry to its next wheel command; ``--report`` writes them with the radio's counts.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import threading
import time
import traceback
import tty
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from colcos_arena import placement
from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import WorldConfig
from colcos_rig import frames
from colcos_rig.rig_config import RigConfig
from colcos_runtime import qos as rosqos
from colcos_twin.bodies import Bodies
from colcos_twin.camera import CAMERA_STALL_S, TwinCamera
from colcos_twin.config import TwinConfig
from colcos_twin.light import Light, Sensed
from colcos_twin.measure import TRUTH_COLUMNS, TRUTH_FILE, TRUTH_PERIOD_S, Measurements
from colcos_twin.radio import RadioTwin

# Independent random streams of the twin's seed (the camera's is camera.CAMERA_STREAM = 1).
LIGHT_STREAM, RADIO_STREAM = 2, 3
CAMERA_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE)


def stream(seed: int, key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed,
                                                                      spawn_key=(key,))))


@dataclass(frozen=True)
class TwinSetup:
    """What the twin emulates: the rig (screen, robots' markers), the world (start poses),
    the twin YAML, the radio IDs, where the dongle's pseudo-terminal is linked."""

    rig: RigConfig
    world: WorldConfig
    config: TwinConfig
    radio_ids: dict[str, int]
    pty_link: Path
    report: Path | None = None

    @property
    def robots(self) -> tuple[str, ...]:
        return tuple(sorted((r for r, _ in self.rig.robots), key=names.robot_index))


class TwinNode(Node):
    """The twin (module docstring)."""

    def __init__(self, setup: TwinSetup) -> None:
        super().__init__(names.TWIN_NODE)
        self.setup = setup
        config = setup.config
        self.robots = setup.robots
        arena = setup.rig.arena
        self.bodies = Bodies(placement.initial_poses(setup.world, DEFAULT_SPEC), DEFAULT_SPEC,
                             arena)
        self.light = Light(DEFAULT_SPEC, arena, config.sensors, stream(config.seed,
                                                                        LIGHT_STREAM))
        self.radio = RadioTwin(setup.radio_ids, config.radio, config.silent,
                               stream(config.seed, RADIO_STREAM), faults_from_s=math.inf)
        self.camera = TwinCamera.from_config(config, setup.rig)
        self.surface = np.zeros((arena.pixels_y, arena.pixels_x, 3), np.uint8)  # screen off
        self.surfaces = 0
        self.measure = Measurements(self.robots)
        self.t0 = time.monotonic()
        self.last_tick = 0.0
        self.trial_start: float | None = None
        self.start_heard_s: float | None = None  # the trial's sim time in the first status
        self.sensed: Sensed | None = None  # this tick's sensing (made when a reply is due)
        self.asked: dict[str, float] = {}  # robot: when its latest telemetry was made
        self.commands = {r: 0 for r in self.robots}
        self.truth_path: list[tuple[float, np.ndarray]] = []  # (trial time, poses), 5 Hz
        self.pty_full = 0
        self.frames_skipped = 0  # camera frames due while the last was still rendering
        self.camera_stalls = 0  # exposures not published CAMERA_STALL_S after (logged)
        self.stall_logged = -1  # the stamp of the last exposure logged as stalled
        self.exposure: tuple[int, float, np.ndarray, list[int], float] | None = None
        self.developed: np.ndarray | None = None  # the rendered frame of ``exposure``
        self.camera_ready = threading.Event()  # the camera thread is free for a frame
        self.camera_ready.set()
        self.exposed = threading.Event()  # an exposure waits for the camera thread
        self.filming = True
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.pty_path = os.ttyname(self.slave)
        link = setup.pty_link
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(self.pty_path)
        self.camera_pub = self.create_publisher(Image, names.CAMERA_IMAGE, CAMERA_QOS)
        self.truth_pub = self.create_publisher(PoseArray, names.TWIN_TRUTH, rosqos.POSE_QOS)
        self.surface_sub = self.create_subscription(
            Image, names.DISPLAY_SURFACE, self._on_surface, rosqos.DISPLAY_SURFACE_QOS)
        self.status_sub = self.create_subscription(
            DiagnosticArray, names.ARENA_STATUS, self._on_status, rosqos.STATUS_QOS)
        self.pose_subs = [self.create_subscription(
            PoseStamped, names.robot_topic(r, names.TRACKED_POSE), self._tracked(r),
            rosqos.POSE_QOS) for r in self.robots]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.physics_timer = self.create_timer(1.0 / config.physics_rate_hz, self._tick,
                                               clock=steady)
        self.camera_timer = self.create_timer(1.0 / config.camera.rate_hz, self._expose,
                                              clock=steady)
        self.frame_done = self.create_guard_condition(self._publish_frame)
        self.camera_thread = threading.Thread(target=self._develop, name="twin-camera",
                                              daemon=True)
        self.camera_thread.start()
        self.get_logger().info(
            f"twin of {len(self.robots)} robots: radio on {link} ({self.pty_path}), camera "
            f"{config.camera.image_width_px}x{config.camera.image_height_px} at "
            f"{config.camera.rate_hz:g} Hz on {names.CAMERA_IMAGE}, truth on "
            f"{names.TWIN_TRUTH}")

    def now(self) -> float:
        return time.monotonic() - self.t0

    def fault_time(self, now: float) -> float:
        """Time since the trial started (-1 before: no fault yet)."""
        return -1.0 if self.trial_start is None else now - self.trial_start

    def _on_surface(self, msg: Image) -> None:
        try:
            surface = codec.decode_rgb_image(msg)
        except MessageFormatError as err:
            self.get_logger().warning(f"ignoring the display's surface: {err}",
                                      throttle_duration_sec=5.0)
            return
        if surface.shape != self.surface.shape:
            self.get_logger().warning(f"ignoring a display surface of {surface.shape}: the "
                                      f"rig's screen is {self.surface.shape}",
                                      throttle_duration_sec=5.0)
            return
        self.surface = surface
        self.surfaces += 1

    def _on_status(self, msg: DiagnosticArray) -> None:
        if self.trial_start is not None:
            return
        state, elapsed = codec.decode_trial(msg)
        if state == names.STATE_RUNNING:
            self.trial_start = self.now() - elapsed  # a late status still dates the start
            self.start_heard_s = elapsed
            self.radio.start_faults(self.trial_start)
            self.get_logger().info(f"trial started at {self.trial_start:.2f} s (heard "
                                   f"{elapsed:.1f} s into it); faults count from then")

    def _tracked(self, robot: str) -> Any:
        def on_pose(msg: PoseStamped) -> None:
            self.measure.tracked(robot, codec.stamp_ns(msg.header.stamp),
                                 codec.decode_pose(msg), self.now())
        return on_pose

    def _telemetry(self, robot: str) -> frames.Telemetry:
        if self.sensed is None:
            self.sensed = self.light.sense(self.surface, self.bodies.poses)
        self.asked[robot] = self.now()
        i = self.robots.index(robot)
        return self.sensed.telemetry(i, self.setup.radio_ids[robot],
                                     system_time=int(self.now() * 1000))

    def _tick(self) -> None:
        """One physics step: radio in, wheels, motion, radio out."""
        now = self.now()
        dt = now - self.last_tick
        self.last_tick = now
        data = b""
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except BlockingIOError:
                break
            except OSError:  # the bridge closed the terminal: nothing to read now
                break
            if not chunk:
                break
            data += chunk
        if data:
            self.radio.receive(data, now)
        self.radio.advance(now)
        for i, robot in enumerate(self.robots):
            self.bodies.set_wheels(i, *self.radio.wheels(robot))
            taken = self.radio.commands(robot)
            if taken > self.commands[robot]:
                self.commands[robot] = taken
                asked = self.asked.pop(robot, None)
                if asked is not None:
                    self.measure.telemetry_to_command_s.append(now - asked)
        if dt > 0:
            self.bodies.step(min(dt, 0.1))  # a stall longer than 0.1 s is not motion
        self.sensed = None
        out = self.radio.due(now, self._telemetry)
        if out:
            try:
                os.write(self.master, out)
            except (BlockingIOError, OSError):
                self.pty_full += 1

    def _expose(self) -> None:
        """A camera frame is due: the bodies' poses now, rendered on the camera thread."""
        now = self.now()
        if not self.camera_ready.is_set():
            self.frames_skipped += 1
            self._check_stall(now)
            return
        # A robot is on the screen once it is switched on, i.e. from its first telemetry
        # request: the calibration before (which needs the corner markers unhidden) sees none.
        on = [i for i, r in enumerate(self.robots) if self.radio.requested(r)]
        self.camera_ready.clear()
        self.exposure = (self.get_clock().now().nanoseconds, now, self.bodies.poses, on,
                         self.fault_time(now))
        self.exposed.set()

    def _check_stall(self, now: float) -> None:
        """Count, once an exposure, a frame not published CAMERA_STALL_S after its exposure
        (a stalled camera loses every robot). Rendered, it waits for a wake-up that is late
        or lost: it is published now, with a warning. Still rendering, the thread is stuck
        or slow: an error names where it is, and the frame goes out once rendered."""
        if self.exposure is None:
            return
        stamp, exposed_at = self.exposure[:2]
        waited = now - exposed_at
        if waited < CAMERA_STALL_S:
            return
        first = self.stall_logged != stamp
        self.stall_logged = stamp
        if first:
            self.camera_stalls += 1
        if self.developed is not None:
            self.get_logger().warning(
                f"camera: the frame exposed at {exposed_at:.2f} s is rendered but not yet "
                f"published after {waited:.1f} s (its wake-up is late or lost); publishing it "
                "now")
            self._publish_frame()
            return
        if first:
            frame = sys._current_frames().get(self.camera_thread.ident or -1)
            where = "".join(traceback.format_stack(frame)) if frame is not None else "(gone)\n"
            self.get_logger().error(
                f"camera: the frame exposed at {exposed_at:.2f} s is not rendered after "
                f"{waited:.1f} s; the camera thread is at:\n{where}")

    def _develop(self) -> None:
        """The camera thread: render each exposure, hand it to the executor to publish."""
        while self.filming:
            if not self.exposed.wait(timeout=0.2):
                continue
            self.exposed.clear()
            if self.exposure is None:
                continue
            _, _, poses, on, fault_t = self.exposure
            self.developed = self.camera.render(self.surface, [self.robots[i] for i in on],
                                                poses[on], fault_t, grey=True)
            self.frame_done.trigger()

    def _publish_frame(self) -> None:
        """Publish the rendered frame and the truth of its exposure."""
        if self.developed is None or self.exposure is None:
            return
        grey = self.developed
        stamp, exposed_at, poses, _, _ = self.exposure
        self.developed = None
        self.camera_ready.set()
        msg = Image(height=grey.shape[0], width=grey.shape[1], encoding="mono8",
                    is_bigendian=0, step=grey.shape[1])
        msg.header.stamp = codec.time_msg(stamp)
        msg.header.frame_id = "camera"
        msg.data = grey.tobytes()
        truth = PoseArray(poses=[_pose(p) for p in poses])
        truth.header.stamp = msg.header.stamp
        truth.header.frame_id = names.ARENA_FRAME
        self.camera_pub.publish(msg)
        self.truth_pub.publish(truth)
        self.measure.rendered(stamp, poses, self.now(), exposed_at)
        t = self.fault_time(exposed_at)
        if self.trial_start is not None and t >= 0.0 and (
                not self.truth_path or t >= self.truth_path[-1][0] + TRUTH_PERIOD_S - 1e-9):
            self.truth_path.append((t, poses))

    def report(self) -> dict[str, Any]:
        return {**self.measure.report(), "radio": self.radio.status(),
                "pty_write_failures": self.pty_full, "display_surfaces": self.surfaces,
                "camera_frames_skipped": self.frames_skipped,
                "camera_stalls": self.camera_stalls,
                "camera_rate_hz": self.setup.config.camera.rate_hz,
                "trial_started_s": self.trial_start, "start_heard_s": self.start_heard_s,
                "ran_s": self.now()}

    def close(self) -> None:
        """Stop the camera, write the report and the true paths (if asked), give the
        terminal back."""
        self.filming = False
        self.camera_thread.join(timeout=2.0)
        if self.setup.report is not None:
            self.setup.report.write_text(json.dumps(self.report(), indent=2) + "\n",
                                         encoding="utf-8")
            with open(self.setup.report.with_name(TRUTH_FILE), "w", newline="",
                      encoding="utf-8") as f:
                out = csv.writer(f)
                out.writerow(TRUTH_COLUMNS)
                for t, poses in self.truth_path:
                    for robot, (x, y, heading) in zip(self.robots, poses):
                        out.writerow([f"{t:.3f}", robot, repr(float(x)), repr(float(y)),
                                      repr(float(heading))])
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.setup.pty_link.is_symlink():
            self.setup.pty_link.unlink()


def _pose(p: np.ndarray) -> Pose:
    pose: Pose = codec.encode_pose(float(p[0]), float(p[1]), float(p[2]), 0).pose
    return pose
