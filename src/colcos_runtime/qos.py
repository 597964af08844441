"""rclpy QoS profiles: the contract's plain :class:`~colcos_interfaces_py.qos.Qos` records
converted to and from rclpy's ``QoSProfile``, and the graph's profiles as rclpy objects."""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from colcos_interfaces_py import qos as contract
from colcos_interfaces_py.qos import INFINITE, Qos

_INFINITE_NS = INFINITE[0] * 1_000_000_000 + INFINITE[1]


def _duration(value: Duration) -> tuple[int, int]:
    ns = int(value.nanoseconds)
    if ns == 0 or ns >= _INFINITE_NS:
        return INFINITE  # rmw reports "unset" as 0 (requested) or infinite (discovered)
    return ns // 1_000_000_000, ns % 1_000_000_000


def _ros_duration(value: tuple[int, int]) -> Duration:
    if tuple(value) == INFINITE:
        return Duration()  # 0 = the middleware default (infinite)
    return Duration(seconds=value[0], nanoseconds=value[1])


def from_rclpy(profile: QoSProfile) -> Qos:
    """The record rosbag2 would store for an offered (discovered) profile."""
    return Qos(
        history=profile.history.name.lower(), depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline=_duration(profile.deadline), lifespan=_duration(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=_duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def to_rclpy(qos: Qos) -> QoSProfile:
    """An rclpy profile for a publisher offering ``qos``."""
    history = HistoryPolicy[qos.history.upper()]
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history = HistoryPolicy.KEEP_LAST
    return QoSProfile(
        history=history, depth=max(1, qos.depth),
        reliability=ReliabilityPolicy[qos.reliability.upper()],
        durability=DurabilityPolicy[qos.durability.upper()],
        deadline=_ros_duration(qos.deadline), lifespan=_ros_duration(qos.lifespan),
        liveliness=LivelinessPolicy[qos.liveliness.upper()],
        liveliness_lease_duration=_ros_duration(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def following(offers: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """A subscription that matches every publisher offering ``offers``, as rosbag2's
    recorder asks: reliable and transient local only when every offer is; reliable and
    volatile while there is no publisher yet; keep last ``depth``."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                   for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


PHEROMONE_IMAGE_QOS = to_rclpy(contract.PHEROMONE_IMAGE)
DISPLAY_SURFACE_QOS = to_rclpy(contract.DISPLAY_SURFACE)
SENSOR_QOS = to_rclpy(contract.SENSOR)
COMMAND_QOS = to_rclpy(contract.COMMAND)
POSE_QOS = to_rclpy(contract.POSE)
CLOCK_QOS = to_rclpy(contract.CLOCK)
STATUS_QOS = to_rclpy(contract.STATUS)
STEP_BARRIER_QOS = to_rclpy(contract.STEP_BARRIER)

# The per-robot, per-step endpoints of arena and robot are created without rclpy's default
# QoS-event handlers (an incompatible-QoS or incompatible-type warning): every handler is a
# waitable the executor adds to its wait set on every spin, and the arena has five
# endpoints a robot (bench/README.md: "Event handlers"). A peer with incompatible QoS is
# still told by its own handlers; our side stays silent.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)
