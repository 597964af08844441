"""QoS profiles of the colcos graph."""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# The screen image: late joiners (a display, a recorder) get the current image at once.
PHEROMONE_IMAGE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Readings, commands and poses: every one counts in lockstep, so reliable, with a history
# deep enough (100 steps) that a listener lagging behind is re-sent what it missed.
SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
COMMAND_QOS = SENSOR_QOS
POSE_QOS = SENSOR_QOS
# /clock: once per control step, like the readings.
CLOCK_QOS = SENSOR_QOS
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# The per-robot, per-step endpoints of arena and robot are created without rclpy's default
# QoS-event handlers (an incompatible-QoS or incompatible-type warning): every handler is a
# waitable the executor adds to its wait set on every spin, and the arena has five
# endpoints a robot (bench/README.md: "Event handlers"). A peer with incompatible QoS is
# still told by its own handlers; our side stays silent.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)
