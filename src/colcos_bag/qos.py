"""QoS profiles as rosbag2 stores them (metadata version 9: policy names as strings).

A profile is a plain frozen record here; the recorder and player convert it from and to
rclpy's ``QoSProfile``. In metadata.yaml ``offered_qos_profiles`` is a YAML sequence of these
mappings; in the MCAP channel metadata it is the same sequence dumped to a YAML string.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from colcos_bag.errors import BagFormatError

# rmw's RMW_DURATION_INFINITE as rosbag2 writes it (sec, nsec).
INFINITE = (9223372036, 854775807)
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown",
              "best_available")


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
                raise BagFormatError(f"QoS {field} {getattr(self, field)!r}: expected one of "
                                     f"{', '.join(allowed)}")

    def to_dict(self) -> dict[str, Any]:
        """The mapping rosbag2 (metadata version 9) writes for this profile."""
        def duration(value: tuple[int, int]) -> dict[str, int]:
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
            raise BagFormatError(f"QoS profile {data!r}: expected a mapping")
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
            raise BagFormatError(f"QoS profile {data!r}: {err!r}") from err


def dump_profiles(profiles: Sequence[Qos]) -> str:
    """The YAML string of the MCAP channel metadata key ``offered_qos_profiles``."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False).strip()


def load_profiles(value: Any) -> tuple[Qos, ...]:
    """Profiles from metadata.yaml (a sequence, or a YAML string in older versions)."""
    if value in (None, ""):
        return ()
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise BagFormatError(f"offered_qos_profiles is not YAML: {err}") from err
    if not isinstance(value, list):
        raise BagFormatError(f"offered_qos_profiles {value!r}: expected a sequence")
    return tuple(Qos.from_dict(item) for item in value)


def playback_profile(offered: Sequence[Qos]) -> Qos:
    """The profile a player offers for a topic: the recorded publishers' (as rosbag2 does).

    Reliability and durability follow the recorded publishers when they all agree, else
    reliable/volatile; history is keep_last with the recorded depth (10 when the
    middleware reported none, as DDS discovery does not carry it).
    """
    if not offered:
        return Qos()
    first = offered[0]
    same = all((p.reliability, p.durability) == (first.reliability, first.durability)
               for p in offered)
    reliability = first.reliability if same else "reliable"
    durability = first.durability if same else "volatile"
    if reliability not in ("reliable", "best_effort"):
        reliability = "reliable"
    if durability not in ("volatile", "transient_local"):
        durability = "volatile"
    depth = max((p.depth for p in offered if p.history == "keep_last"), default=0)
    return Qos(history="keep_last", depth=depth if depth > 0 else 10,
               reliability=reliability, durability=durability,
               deadline=first.deadline if same else INFINITE,
               lifespan=first.lifespan if same else INFINITE)
