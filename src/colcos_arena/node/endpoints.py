"""The arena's publishers, subscriptions and services for N robots, and what the graph shows
of them (the questions the start-up barrier asks)."""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Sequence
from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState, LaserScan
from std_msgs.msg import UInt64
from std_srvs.srv import Trigger

from colcos_arena.node import startup
from colcos_interfaces_py import names
from colcos_runtime import qos

OnWheelCmd = Callable[[int, JointState], None]
OnTrackedPose = Callable[[int, PoseStamped], None]
OnRelease = Callable[[int, Trigger.Request, Trigger.Response], Trigger.Response]
OnStepRecorded = Callable[[UInt64], None]


class Endpoints:
    """Every endpoint of the arena ``node`` for ``robots``; the callbacks get the robot's index.

    Rig mode (``rig``): no readings or pose publishers (the robots and the tracker publish
    those), a tracked_pose subscription per robot instead. ``on_step_recorded``: the
    recorder is in the lockstep barrier (the request publisher and the answer subscription,
    ``colcos_arena.node.step_barrier``).
    """

    def __init__(self, node: Node, robots: Sequence[str], *, rig: bool,
                 on_wheel_cmd: OnWheelCmd, on_tracked_pose: OnTrackedPose,
                 on_release: OnRelease, on_step_recorded: OnStepRecorded | None = None
                 ) -> None:
        self.node = node
        self.robots = list(robots)
        self.rig = rig
        self.on_send: Callable[[str], None] | None = None  # told the topic of every send
        self.clock_pub = node.create_publisher(Clock, names.CLOCK, qos.CLOCK_QOS)
        self.image_pub = node.create_publisher(Image, names.PHEROMONE_IMAGE,
                                               qos.PHEROMONE_IMAGE_QOS)
        self.status_pub = node.create_publisher(DiagnosticArray, names.ARENA_STATUS,
                                                qos.STATUS_QOS)
        sims = [] if rig else self.robots
        self.colour_pubs = self._robot_publishers(Image, names.COLOUR_SENSORS, sims)
        self.prox_pubs = self._robot_publishers(LaserScan, names.PROXIMITY, sims)
        self.pose_pubs = self._robot_publishers(PoseStamped, names.TRACKED_POSE, sims,
                                                qos.POSE_QOS)
        self.pose_subs = [node.create_subscription(
            PoseStamped, names.robot_topic(r, names.TRACKED_POSE),
            partial(on_tracked_pose, i), qos.POSE_QOS)
            for i, r in enumerate(robots if rig else [])]
        self.cmd_subs = [node.create_subscription(
            JointState, names.robot_topic(r, names.WHEEL_CMD),
            partial(on_wheel_cmd, i), qos.COMMAND_QOS,
            event_callbacks=qos.QUIET_SUBSCRIPTION) for i, r in enumerate(robots)]
        self.release_srvs = [node.create_service(
            Trigger, names.robot_topic(r, names.RELEASE_PHEROMONE), partial(on_release, i))
            for i, r in enumerate(robots)]
        self.step_sent_pub: Publisher | None = None
        self.step_recorded_sub: Subscription | None = None
        if on_step_recorded is not None:
            self.step_sent_pub = node.create_publisher(DiagnosticArray, names.STEP_SENT,
                                                       qos.STEP_BARRIER_QOS)
            self.step_recorded_sub = node.create_subscription(
                UInt64, names.STEP_RECORDED, on_step_recorded, qos.STEP_BARRIER_QOS)

    def send(self, pub: Publisher, msg: Any) -> None:
        """Publish ``msg`` on ``pub`` (one of the topics of :meth:`step_topics`)."""
        pub.publish(msg)
        if self.on_send is not None:
            self.on_send(pub.topic_name)

    def step_topics(self) -> list[str]:
        """The topics of a lockstep step: what we publish, and every robot's wheel_cmd."""
        return [p.topic_name for p in self._step_publishers()] + [
            s.topic_name for s in self.cmd_subs]

    def _step_publishers(self) -> list[Publisher]:
        return [self.clock_pub, self.image_pub, self.status_pub, *self.pose_pubs,
                *self.colour_pubs, *self.prox_pubs]

    def _robot_publishers(self, kind: Any, topic: str, robots: list[str],
                          profile: QoSProfile = qos.SENSOR_QOS) -> list[Publisher]:
        return [self.node.create_publisher(kind, names.robot_topic(r, topic), profile,
                                           event_callbacks=qos.QUIET_PUBLISHER)
                for r in robots]

    def missing_robots(self, have_pose: Iterable[bool]) -> list[str]:
        """Robots not there yet: the node publishing the robot's wheel_cmd must subscribe to
        its colour_sensors and proximity (other listeners, e.g. a recorder, do not count).

        Rig mode: robots without a wheel_cmd publisher or without a tracked pose yet
        (``have_pose``, one flag per robot; not looked at outside rig mode).
        """
        if self.rig:
            ready = [sub.get_publisher_count() >= 1 and bool(have)
                     for sub, have in zip(self.cmd_subs, have_pose)]
        else:
            ready = [all(startup.commander_listens(self._commanders(i), self._topic(pub))
                         for pub in (self.colour_pubs[i], self.prox_pubs[i]))
                     for i in range(len(self.robots))]
        return [r for r, ok in zip(self.robots, ready) if not ok]

    def unmatched(self, wait_for: Collection[str]) -> list[str]:
        """Topics we publish with a listener not matched yet, or without every ``wait_for``
        node among their listeners; and, with the recorder in the lockstep barrier, its
        answer topic until our subscription has matched a publisher of it."""
        extra = [] if self.step_sent_pub is None else [self.step_sent_pub]
        topics = startup.unmatched_topics([self._topic(p) for p in (
            *self._step_publishers(), *extra)], wait_for)
        if (self.step_recorded_sub is not None
                and self.step_recorded_sub.get_publisher_count() < 1):
            topics.append(self.step_recorded_sub.topic_name)
        return topics

    def absent_status_listeners(self, nodes: Collection[str]) -> list[str]:
        """The ``nodes`` not yet subscribed to ``/arena/status`` and matched, each labelled
        as the time-out names it (``startup.absent_listeners``)."""
        if not nodes:
            return []
        return startup.absent_listeners(self._topic(self.status_pub), nodes)

    def _commanders(self, i: int) -> set[startup.Participant]:
        return {(e.node_name, e.node_namespace) for e in
                self.node.get_publishers_info_by_topic(self.cmd_subs[i].topic_name)}

    def _topic(self, pub: Publisher) -> startup.Topic:
        listeners = self.node.get_subscriptions_info_by_topic(pub.topic_name)
        return startup.Topic(pub.topic_name, tuple((e.node_name, e.node_namespace)
                                                   for e in listeners),
                             pub.get_subscription_count())
