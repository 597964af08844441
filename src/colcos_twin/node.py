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

import sys
import threading
import time
import traceback
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import MessageFormatError
from colcos_runtime import qos as rosqos
from colcos_twin.dongle import Dongle
from colcos_twin.loop import Exposure, Stall, TwinLoop, TwinSetup

CAMERA_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE)


class TwinNode(Node):
    """The twin (module docstring): ``loop.TwinLoop`` on timers, topics and a camera
    thread."""

    def __init__(self, setup: TwinSetup) -> None:
        super().__init__(names.TWIN_NODE)
        self.setup = setup
        config = setup.config
        self.robots = setup.robots
        self.t0 = time.monotonic()
        self.loop = TwinLoop(setup, self.now)
        self.exposure: Exposure | None = None  # the frame being rendered or published
        self.developed: np.ndarray | None = None  # the rendered frame of ``exposure``
        self.camera_ready = threading.Event()  # the camera thread is free for a frame
        self.camera_ready.set()
        self.exposed = threading.Event()  # an exposure waits for the camera thread
        self.filming = True
        self.dongle = Dongle(setup.pty_link)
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
            f"twin of {len(self.robots)} robots: radio on {setup.pty_link} "
            f"({self.dongle.path}), camera "
            f"{config.camera.image_width_px}x{config.camera.image_height_px} at "
            f"{config.camera.rate_hz:g} Hz on {names.CAMERA_IMAGE}, truth on "
            f"{names.TWIN_TRUTH}")

    def now(self) -> float:
        return time.monotonic() - self.t0

    def _on_surface(self, msg: Image) -> None:
        try:
            surface = codec.decode_rgb_image(msg)
        except MessageFormatError as err:
            self.get_logger().warning(f"ignoring the display's surface: {err}",
                                      throttle_duration_sec=5.0)
            return
        ignored = self.loop.show(surface)
        if ignored is not None:
            self.get_logger().warning(ignored, throttle_duration_sec=5.0)

    def _on_status(self, msg: DiagnosticArray) -> None:
        if self.loop.trial_start is not None:
            return
        state, elapsed = codec.decode_trial(msg)
        if self.loop.status(state, elapsed, self.now()):
            self.get_logger().info(f"trial started at {self.loop.trial_start:.2f} s (heard "
                                   f"{elapsed:.1f} s into it); faults count from then")

    def _tracked(self, robot: str) -> Any:
        def on_pose(msg: PoseStamped) -> None:
            self.loop.tracked(robot, codec.stamp_ns(msg.header.stamp),
                              codec.decode_pose(msg), self.now())
        return on_pose

    def _tick(self) -> None:
        """One physics step: radio in, wheels, motion, radio out."""
        now = self.now()
        out = self.loop.tick(now, self.dongle.read())
        if out:
            self.dongle.write(out)

    def _expose(self) -> None:
        """A camera frame is due: the bodies' poses now, rendered on the camera thread."""
        now = self.now()
        if not self.camera_ready.is_set():
            self._stalled(self.loop.busy(self.exposure, self.developed is not None, now), now)
            return
        self.camera_ready.clear()
        self.exposure = self.loop.expose(self.get_clock().now().nanoseconds, now)
        self.exposed.set()

    def _stalled(self, stall: Stall, now: float) -> None:
        """A rendered frame whose wake-up is late or lost is published now, with a warning;
        a render stuck or slow is named with where the camera thread is (the frame goes out
        once rendered)."""
        if stall is Stall.NONE or self.exposure is None:
            return
        exposed_at = self.exposure.at_s
        waited = now - exposed_at
        if stall is Stall.LATE:
            self.get_logger().warning(
                f"camera: the frame exposed at {exposed_at:.2f} s is rendered but not yet "
                f"published after {waited:.1f} s (its wake-up is late or lost); publishing it "
                "now")
            self._publish_frame()
            return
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
            exposure = self.exposure
            if exposure is None:
                continue
            self.developed = self.loop.camera.render(
                self.loop.surface, [self.robots[i] for i in exposure.on],
                exposure.poses[exposure.on], exposure.fault_s, grey=True)
            self.frame_done.trigger()

    def _publish_frame(self) -> None:
        """Publish the rendered frame and the truth of its exposure."""
        if self.developed is None or self.exposure is None:
            return
        grey = self.developed
        exposure = self.exposure
        self.developed = None
        self.camera_ready.set()
        msg = Image(height=grey.shape[0], width=grey.shape[1], encoding="mono8",
                    is_bigendian=0, step=grey.shape[1])
        msg.header.stamp = codec.time_msg(exposure.stamp)
        msg.header.frame_id = "camera"
        msg.data = grey.tobytes()
        truth = PoseArray(poses=[_pose(p) for p in exposure.poses])
        truth.header.stamp = msg.header.stamp
        truth.header.frame_id = names.ARENA_FRAME
        self.camera_pub.publish(msg)
        self.truth_pub.publish(truth)
        self.loop.published(exposure, self.now())

    def report(self) -> dict[str, Any]:
        return self.loop.report(self.now(), self.dongle.write_failures)

    def close(self) -> None:
        """Stop the camera, write the report and the true paths (if asked), give the
        terminal back."""
        self.filming = False
        self.camera_thread.join(timeout=2.0)
        if self.setup.report is not None:
            self.loop.write_report(self.setup.report, self.now(), self.dongle.write_failures)
        self.dongle.close()


def _pose(p: np.ndarray) -> Pose:
    pose: Pose = codec.encode_pose(float(p[0]), float(p[1]), float(p[2]), 0).pose
    return pose
