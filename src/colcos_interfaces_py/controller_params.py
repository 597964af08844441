"""The robot controller's parameters (the ``controller`` section of the world YAML).

Part of the world schema: the arena validates them against the world (the channels it
draws), the robot node and the batch engine run the controller with them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

from colcos_interfaces_py.settings import setting
from colcos_interfaces_py.spec import BLUE, RED


class Channel(enum.Enum):
    """Screen colour channel that carries a pheromone type."""

    RED = "red"
    GREEN = "green"
    BLUE = "blue"

    @property
    def index(self) -> int:
        return {"red": RED, "green": 1, "blue": BLUE}[self.value]


@dataclass(frozen=True, kw_only=True)
class ControllerParams:
    """The robot's behaviour parameters (docs/parameters.md gives each source)."""

    base_speed_m_s: float = setting(0.04, "v_b, forward speed (eq. 9-10) and V0 (wandering)",
                                    lo=0.0, hi=0.1, lo_open=True,
                                    source="paper III-A: 4 cm/s")
    turn_gain_m_s_rad: float = setting(0.06, "G_t of eq. 9-10: wheel speed difference / 2 "
                                       "per rad of heading error (4 rad/s per rad)",
                                       lo=0.0, hi=1.0, lo_open=True,
                                       source="chosen (CALIBRATION.md)")
    max_turn_rate_rad_s: float = setting(3.0, "cap on the turn rate", lo=0.0, hi=20.0,
                                         lo_open=True, source="chosen (CALIBRATION.md)")
    guide_threshold: float = setting(40.0, "attractive mean (0-255 levels) that enters "
                                     "pheromone-guided motion", lo=0.0, hi=255.0,
                                     source="chosen (CALIBRATION.md)")
    stop_threshold: float = setting(235.0, "attractive mean (0-255 levels) that stops the "
                                    "robot", lo=0.0, hi=255.0,
                                    source="chosen (CALIBRATION.md)")
    wander_turn_max_rad: float = setting(math.pi / 3, "wander turn theta_w ~ U(-max, max)",
                                         lo=0.0, hi=math.pi, source="chosen (CALIBRATION.md)")
    wander_interval_s: float = setting(8.0, "mean of the exponential time between wander "
                                       "turns", lo=0.0, hi=1e6, lo_open=True,
                                       source="calibrated (docs/calibration.md; prior "
                                       "study: 3)")
    avoid_range_m: float = setting(0.03, "proximity range (surface to surface) that "
                                   "triggers avoidance", lo=0.0, hi=1.0,
                                   source="chosen (CALIBRATION.md)")
    avoid_turn_min_rad: float = setting(math.pi / 2, "avoidance turn ~ U(min, max) away "
                                        "from the obstacle", lo=0.0, hi=2 * math.pi,
                                        source="chosen (CALIBRATION.md)")
    avoid_turn_max_rad: float = setting(2.356, "see avoid_turn_min_rad (2.356 rad = 135 deg)",
                                        lo=0.0, hi=2 * math.pi,
                                        source="calibrated (docs/calibration.md; prior "
                                        "study: pi)")
    avoid_straight_s: float = setting(0.3, "straight run after the avoidance turn, "
                                      "ignoring pheromones (runs ceil(s / dt) steps: 2 at "
                                      "5 Hz)", lo=0.0, hi=60.0,
                                      source="calibrated (docs/calibration.md; prior "
                                      "study: 0.5)")
    release: bool = setting(True, "release repellent when stopped (false: the paper's "
                            "single-pheromone ablation)", source="paper IV-B")
    attractive_channel: Channel = setting(Channel.BLUE, "screen channel of the attractive "
                                          "pheromone", source="paper III-B text (erratum 1)")
    repellent_channel: Channel = setting(Channel.RED, "screen channel of the repellent "
                                         "pheromone", source="paper III-B text (erratum 1)")

    def __post_init__(self) -> None:
        if self.avoid_turn_min_rad > self.avoid_turn_max_rad:
            raise ValueError(f"avoid_turn_min_rad {self.avoid_turn_min_rad!r} must be <= "
                             f"avoid_turn_max_rad {self.avoid_turn_max_rad!r}")
        if self.guide_threshold > self.stop_threshold:
            raise ValueError(f"guide_threshold {self.guide_threshold!r} must be <= "
                             f"stop_threshold {self.stop_threshold!r}")


def release_follows_repellent(world: dict[str, Any]) -> dict[str, Any]:
    """A world mapping whose ``repellent: {enabled: false}`` also stops robots releasing.

    Returns the mapping with ``controller.release`` set from ``repellent.enabled`` unless
    the controller section sets it itself (the YAML-level twin of ``with_repellent``).
    """
    repellent = world.get("repellent")
    controller = world.get("controller") or {}
    if isinstance(repellent, dict) and "enabled" in repellent and isinstance(
            controller, dict) and "release" not in controller:
        world = {**world, "controller": {**controller, "release": repellent["enabled"]}}
    return world
