"""QoS profiles of the colcos graph, as plain records (no rclpy).

:class:`Qos` is one profile with rosbag2's policy names; ``colcos_runtime.qos`` builds the
rclpy profiles of the nodes from the constants below, and the bag stores the same records in
its metadata (``colcos_bag.metadata_qos``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypedDict

# rmw's RMW_DURATION_INFINITE as rosbag2 writes it (sec, nsec).
INFINITE = (9223372036, 854775807)
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown",
              "best_available")


class DurationMapping(TypedDict):
    """A duration as rosbag2 writes it."""

    sec: int
    nsec: int


class QosMapping(TypedDict):
    """One profile as rosbag2 (metadata version 9) writes it."""

    history: str
    depth: int
    reliability: str
    durability: str
    deadline: DurationMapping
    lifespan: DurationMapping
    liveliness: str
    liveliness_lease_duration: DurationMapping
    avoid_ros_namespace_conventions: bool


@dataclass(frozen=True)
class Qos:
    """One offered QoS profile; durations are (sec, nsec), ``INFINITE`` when unset."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for field, allowed in (("history", HISTORY), ("reliability", RELIABILITY),
                               ("durability", DURABILITY), ("liveliness", LIVELINESS)):
            if getattr(self, field) not in allowed:
                raise ValueError(f"QoS {field} {getattr(self, field)!r}: expected one of "
                                 f"{', '.join(allowed)}")

    def to_dict(self) -> QosMapping:
        """The mapping rosbag2 (metadata version 9) writes for this profile."""
        def duration(value: tuple[int, int]) -> DurationMapping:
            return {"sec": int(value[0]), "nsec": int(value[1])}
        return {
            "history": self.history, "depth": int(self.depth),
            "reliability": self.reliability, "durability": self.durability,
            "deadline": duration(self.deadline), "lifespan": duration(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": duration(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, data: Any) -> Qos:
        """A profile from a version 9 mapping (names) or a version 8 one (rmw enum numbers)."""
        if not isinstance(data, dict):
            raise ValueError(f"QoS profile {data!r}: expected a mapping")
        try:
            def policy(key: str, names: tuple[str, ...]) -> str:
                value = data[key]
                return names[value] if isinstance(value, int) else str(value)

            def duration(key: str) -> tuple[int, int]:
                return int(data[key]["sec"]), int(data[key]["nsec"])

            return cls(history=policy("history", HISTORY), depth=int(data["depth"]),
                       reliability=policy("reliability", RELIABILITY),
                       durability=policy("durability", DURABILITY),
                       deadline=duration("deadline"), lifespan=duration("lifespan"),
                       liveliness=policy("liveliness", LIVELINESS),
                       liveliness_lease_duration=duration("liveliness_lease_duration"),
                       avoid_ros_namespace_conventions=bool(
                           data["avoid_ros_namespace_conventions"]))
        except (KeyError, IndexError, TypeError, ValueError) as err:
            raise ValueError(f"QoS profile {data!r}: {err!r}") from err


# The screen image: late joiners (a display, a recorder) get the current image at once.
PHEROMONE_IMAGE = Qos(history="keep_last", depth=1, reliability="reliable",
                      durability="transient_local", liveliness="system_default")
# What the display shows (its surface): late joiners (a monitor, the twin) get the current
# surface at once.
DISPLAY_SURFACE = Qos(history="keep_last", depth=1, reliability="reliable",
                      durability="transient_local", liveliness="system_default")
# Readings, commands and poses: every one counts in lockstep, so reliable, with a history
# deep enough (100 steps) that a listener lagging behind is re-sent what it missed.
SENSOR = Qos(history="keep_last", depth=100, reliability="reliable", durability="volatile",
             liveliness="system_default")
COMMAND = SENSOR
POSE = SENSOR
# /clock: once per control step, like the readings.
CLOCK = SENSOR
STATUS = Qos(history="keep_last", depth=1, reliability="reliable",
             durability="transient_local", liveliness="system_default")
# The recorder's part in the lockstep barrier: one request and one answer a step, each sent
# again until answered, so a shallow reliable queue is enough.
STEP_BARRIER = Qos(history="keep_last", depth=10, reliability="reliable",
                   durability="volatile", liveliness="system_default")
