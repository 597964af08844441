"""QoS profiles as rosbag2 stores them (metadata version 9: policy names as strings).

A profile is the contract's plain record (``colcos_interfaces_py.qos.Qos``); the runtime
converts it from and to rclpy's ``QoSProfile``. In metadata.yaml ``offered_qos_profiles``
is a YAML sequence of these mappings; in the MCAP channel metadata it is the same sequence
dumped to a YAML string.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import yaml

from colcos_bag.errors import BagFormatError
from colcos_interfaces_py.qos import INFINITE, Qos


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
    try:
        return tuple(Qos.from_dict(item) for item in value)
    except ValueError as err:
        raise BagFormatError(str(err)) from err


def playback_profile(offered: Sequence[Qos]) -> Qos:
    """The profile a player offers for a topic: the recorded publishers' (as rosbag2 does).

    Reliability and durability follow the recorded publishers when they all agree, else
    reliable/volatile. A reliable volatile topic is played keep-all: a sample leaves the
    player's queue only once every matched subscriber has acknowledged it, so one that is
    slow, or that matched the player after the player matched it, is sent every sample
    (a keep-last queue drops the oldest unacknowledged one when full). Otherwise history is
    keep_last with the recorded depth (10 when the middleware reported none, as DDS
    discovery does not carry it): a transient-local queue is what late joiners get.
    """
    if not offered:
        return Qos(history="keep_all")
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
    lossless = (reliability, durability) == ("reliable", "volatile")
    return Qos(history="keep_all" if lossless else "keep_last",
               depth=depth if depth > 0 else 10,
               reliability=reliability, durability=durability,
               deadline=first.deadline if same else INFINITE,
               lifespan=first.lifespan if same else INFINITE)
