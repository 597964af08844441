"""The subscription QoS that follows the publishers' offers (recorder, Foxglove bridge)."""

from __future__ import annotations

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from colcos_runtime import qos

R, B = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
T, V = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE


def offer(reliability: ReliabilityPolicy, durability: DurabilityPolicy) -> QoSProfile:
    return QoSProfile(depth=1, reliability=reliability, durability=durability)


@pytest.mark.parametrize("offers, expected", [
    ([], (R, V)),  # no publisher yet
    ([offer(R, T)], (R, T)),
    ([offer(R, T), offer(R, V)], (R, V)),
    ([offer(B, V)], (B, V)),
    ([offer(R, V), offer(B, T)], (B, V)),
])
def test_following_asks_what_every_publisher_offers(
        offers: list[QoSProfile],
        expected: tuple[ReliabilityPolicy, DurabilityPolicy]) -> None:
    profile = qos.following(offers, 7)
    assert (profile.reliability, profile.durability) == expected
    assert (profile.history, profile.depth) == (HistoryPolicy.KEEP_LAST, 7)
