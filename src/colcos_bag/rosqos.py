"""Conversions between rclpy QoS profiles and the bag's plain :class:`~colcos_bag.qos.Qos`."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from colcos_bag.qos import INFINITE, Qos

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
