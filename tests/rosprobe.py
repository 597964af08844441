"""An in-test ROS participant (own context, own domain) that stands in for a robot."""

from __future__ import annotations

import threading
import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger

from colcos_interfaces_py import codec, names
from colcos_runtime import qos


def spin_all(parts: list[_Participant], condition: Any, timeout: float) -> bool:
    """Spin every participant in turn (lockstep waits for all of them) until ``condition``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        for part in parts:
            part.executor.spin_once(timeout_sec=0.02 / len(parts))
    return bool(condition())


class _Participant:
    """A node in its own context and domain, spun by hand from the test."""

    def __init__(self, name: str, domain: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition: Any, timeout: float) -> bool:
        return spin_all([self], condition, timeout)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class FakeRobot(_Participant):
    """Answers a robot's readings with a chosen command and calls its release service."""

    def __init__(self, robot: str, domain: int, others: tuple[str, ...] = ()) -> None:
        super().__init__(f"fake_{robot}", domain)
        self.robot = robot
        self.command = (0.0, 0.0)
        self.stamps: list[int] = []
        self.pub = self.node.create_publisher(
            JointState, names.robot_topic(robot, names.WHEEL_CMD), qos.COMMAND_QOS)
        self.client = self.node.create_client(
            Trigger, names.robot_topic(robot, names.RELEASE_PHEROMONE))
        self._prox: set[int] = set()
        self._colour: set[int] = set()
        self.subs = [
            self.node.create_subscription(
                Image, names.robot_topic(robot, names.COLOUR_SENSORS),
                lambda m: self._got(self._colour, m), qos.SENSOR_QOS),
            self.node.create_subscription(
                LaserScan, names.robot_topic(robot, names.PROXIMITY),
                lambda m: self._got(self._prox, m), qos.SENSOR_QOS),
        ]
        # Other robots of the world, kept driving so that the trial does not end.
        for other in others:
            pub = self.node.create_publisher(
                JointState, names.robot_topic(other, names.WHEEL_CMD), qos.COMMAND_QOS)
            self.subs.append(self.node.create_subscription(
                LaserScan, names.robot_topic(other, names.PROXIMITY),
                lambda m, pub=pub: pub.publish(codec.encode_wheel_cmd(
                    codec.stamp_ns(m.header.stamp), 1.0, 1.0)), qos.SENSOR_QOS))
            self.subs.append(self.node.create_subscription(
                Image, names.robot_topic(other, names.COLOUR_SENSORS), lambda m: None,
                qos.SENSOR_QOS))

    def _got(self, seen: set[int], msg: Any) -> None:
        stamp = codec.stamp_ns(msg.header.stamp)
        seen.add(stamp)
        if stamp in self._colour and stamp in self._prox:
            self.stamps.append(stamp)
            self.pub.publish(codec.encode_wheel_cmd(stamp, *self.command))

    def release(self, timeout: float = 10.0) -> Trigger.Response:
        if not self.client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"release service of {self.robot} not found")
        future = self.client.call_async(Trigger.Request())
        if not self.spin_until(future.done, timeout):
            raise AssertionError("release call not answered")
        return future.result()



class FakeArena(_Participant):
    """Publishes hand-made readings to one robot and collects its wheel commands."""

    def __init__(self, robot: str, domain: int) -> None:
        super().__init__("fake_arena", domain)
        self.robot = robot
        self.commands: dict[int, tuple[float, float]] = {}
        self.colour_pub = self.node.create_publisher(
            Image, names.robot_topic(robot, names.COLOUR_SENSORS), qos.SENSOR_QOS)
        self.prox_pub = self.node.create_publisher(
            LaserScan, names.robot_topic(robot, names.PROXIMITY), qos.SENSOR_QOS)
        self.sub = self.node.create_subscription(
            JointState, names.robot_topic(robot, names.WHEEL_CMD), self._on_cmd,
            qos.COMMAND_QOS)
        self.releases = 0
        self.srv = self.node.create_service(
            Trigger, names.robot_topic(robot, names.RELEASE_PHEROMONE), self._on_release)

    def _on_cmd(self, msg: JointState) -> None:
        speeds = dict(zip(msg.name, msg.velocity))
        self.commands[codec.stamp_ns(msg.header.stamp)] = (
            speeds[names.LEFT_WHEEL], speeds[names.RIGHT_WHEEL])

    def _on_release(self, request: Any, response: Trigger.Response) -> Trigger.Response:
        self.releases += 1
        response.success = True
        response.message = "released"
        return response

    def wait_for_robot(self, timeout: float = 30.0) -> None:
        if not self.spin_until(lambda: self.colour_pub.get_subscription_count() > 0
                               and self.prox_pub.get_subscription_count() > 0, timeout):
            raise AssertionError(f"{self.robot} did not subscribe to its sensors")

    def send(self, stamp: int, colour: Image, proximity: LaserScan,
             timeout: float = 10.0) -> tuple[float, float]:
        """Publish one reading pair at ``stamp`` and return the command answering it."""
        colour.header.stamp = codec.time_msg(stamp)
        proximity.header.stamp = codec.time_msg(stamp)
        # Re-sent until answered: the robot may not have matched our publisher yet when it
        # already shows as a subscriber to us (discovery is not symmetric in time), and it
        # answers each stamp once, so repeats are harmless.
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.colour_pub.publish(colour)
            self.prox_pub.publish(proximity)
            if self.spin_until(lambda: stamp in self.commands, 0.5):
                return self.commands[stamp]
        raise AssertionError(f"no wheel_cmd answered the reading at {stamp} ns")


class FakeTracker(_Participant):
    """Stands in for a rig's camera tracker and its robots' command links.

    Publishes ``/<robot>/tracked_pose`` for every robot whose pose is not ``None`` and its
    ``wheel_cmd`` (stamped with the ROS clock, as the serial bridge's readings are), both at
    ``rate_hz``; calls release services; keeps the arena's latest image and status.
    """

    def __init__(self, robots: tuple[str, ...], domain: int, rate_hz: float = 20.0) -> None:
        super().__init__("fake_tracker", domain)
        self.poses: dict[str, tuple[float, float, float] | None] = {r: None for r in robots}
        self.commands: dict[str, tuple[float, float]] = {r: (0.0, 0.0) for r in robots}
        self.pose_pubs = {r: self.node.create_publisher(
            PoseStamped, names.robot_topic(r, names.TRACKED_POSE), qos.POSE_QOS)
            for r in robots}
        self.cmd_pubs = {r: self.node.create_publisher(
            JointState, names.robot_topic(r, names.WHEEL_CMD), qos.COMMAND_QOS)
            for r in robots}
        self.clients = {r: self.node.create_client(
            Trigger, names.robot_topic(r, names.RELEASE_PHEROMONE)) for r in robots}
        self.image: Image | None = None
        self.status: dict[str, str] = {}
        self.statuses: list[dict[str, str]] = []  # every status, in arrival order
        self.status_level = -1
        self.image_sub = self.node.create_subscription(
            Image, names.PHEROMONE_IMAGE, self._on_image, qos.PHEROMONE_IMAGE_QOS)
        self.status_sub = self.node.create_subscription(
            DiagnosticArray, names.ARENA_STATUS, self._on_status, qos.STATUS_QOS)
        self.timer = self.node.create_timer(1.0 / rate_hz, self._publish)

    def _publish(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        for robot, pose in self.poses.items():
            if pose is not None:
                self.pose_pubs[robot].publish(codec.encode_pose(*pose, now))
            self.cmd_pubs[robot].publish(codec.encode_wheel_cmd(now, *self.commands[robot]))

    def _on_image(self, msg: Image) -> None:
        self.image = msg

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.status = {kv.key: kv.value for kv in msg.status[0].values}
        self.statuses.append(self.status)
        self.status_level = int.from_bytes(msg.status[0].level, "little") if isinstance(
            msg.status[0].level, bytes) else int(msg.status[0].level)

    def release(self, robot: str, timeout: float = 10.0) -> Trigger.Response:
        client = self.clients[robot]
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"release service of {robot} not found")
        future = client.call_async(Trigger.Request())
        if not self.spin_until(future.done, timeout):
            raise AssertionError(f"release call of {robot} not answered")
        return future.result()


class ThreadedParticipant(_Participant):
    """A node in its own context and domain, spun in a thread of its own (for a test that
    waits on processes meanwhile): create its subscriptions, then :meth:`start`."""

    def __init__(self, name: str, domain: int) -> None:
        super().__init__(name, domain)
        self.running = False
        self.thread = threading.Thread(target=self._spin, daemon=True)

    def start(self) -> None:
        self.running = True
        self.thread.start()

    def _spin(self) -> None:
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        if self.running:
            self.running = False
            self.thread.join()
        super().close()
