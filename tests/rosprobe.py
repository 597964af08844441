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


class FakeRobot:
    """Answers a robot's readings with a chosen command and calls its release service."""

    def __init__(self, robot: str, domain: int, others: tuple[str, ...] = ()) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node(f"fake_{robot}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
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

    def spin_until(self, condition: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return bool(condition())

    def release(self, timeout: float = 10.0) -> Trigger.Response:
        if not self.client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"release service of {self.robot} not found")
        future = self.client.call_async(Trigger.Request())
        if not self.spin_until(future.done, timeout):
            raise AssertionError("release call not answered")
        return future.result()

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
