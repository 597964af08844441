"""An in-test ROS participant (own context, own domain) that stands in for a robot."""

from __future__ import annotations

import time
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger

from colcos_interfaces_py import codec, names, qos


class _Participant:
    """A node in its own context and domain, spun by hand from the test."""

    def __init__(self, name: str, domain: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return bool(condition())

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
        self.colour_pub.publish(colour)
        self.prox_pub.publish(proximity)
        if not self.spin_until(lambda: stamp in self.commands, timeout):
            raise AssertionError(f"no wheel_cmd answered the reading at {stamp} ns")
        return self.commands[stamp]
