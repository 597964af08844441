"""The robot's physical description, shared by the simulator and the real-robot drivers.

Values are the paper's where it gives them (section III-A: 4 cm body, sensors 3 cm apart);
the rest are chosen and listed in docs/parameters.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_interfaces_py.settings import setting

# Colour sensor j sits at Y+, X+, Y-, X- of the robot frame (paper Fig. 4); X+ is forward.
SENSOR_ANGLES_RAD = (math.pi / 2, 0.0, -math.pi / 2, math.pi)
SENSOR_COUNT = len(SENSOR_ANGLES_RAD)
# Channels of one sensor pixel in the rgba16 colour_sensors image.
RED, GREEN, BLUE, CLEAR = range(4)
ADC_MAX = 65535


@dataclass(frozen=True, kw_only=True)
class RobotSpec:
    """Geometry, drive and sensor model of one micro robot (SI units)."""

    radius_m: float = setting(0.02, "body radius (a 4 cm circle)", lo=0.0, lo_open=True,
                              hi=1.0, source="paper III-A")
    sensor_offset_m: float = setting(0.015, "colour sensor to robot centre", lo=0.0, hi=1.0,
                                     source="paper III-A: 3 cm between opposite sensors")
    wheel_radius_m: float = setting(0.01, "wheel radius: wheel_cmd rad/s times this is m/s",
                                    lo=0.0, lo_open=True, hi=1.0,
                                    source="chosen: a 2 cm wheel fits a 4 cm robot")
    wheel_base_m: float = setting(0.03, "distance between the wheels' contact points",
                                  lo=0.0, lo_open=True, hi=1.0,
                                  source="chosen: inside the 4 cm body")
    max_wheel_speed_rad_s: float = setting(10.0, "fastest wheel speed (10 cm/s); faster "
                                           "commands run at it",
                                           lo=0.0, lo_open=True, hi=1e4,
                                           source="chosen: 2x v_b plus the turn margin")
    counts_per_level: float = setting(128.0, "colour ADC counts per screen level; 128 leaves "
                                      "the analytic field room up to level 511", lo=0.0,
                                      lo_open=True, hi=257.0,
                                      source="chosen: no public firmware defines it")
    proximity_angles_rad: tuple[float, ...] = setting(
        (math.radians(-40.0), 0.0, math.radians(40.0)), "front proximity beam directions "
        "(like the robot's three front IR sensors)", lo=-math.pi, hi=math.pi,
        source="chosen: +-60 deg front cone (CALIBRATION.md)")
    proximity_half_width_rad: float = setting(math.radians(20.0), "half-width of each beam's "
                                              "cone", lo=0.0, hi=math.pi,
                                              source="chosen: beams tile the cone")
    proximity_range_m: float = setting(0.05, "proximity range, surface to surface; farther "
                                       "reads +inf", lo=0.0, lo_open=True, hi=10.0,
                                       source="chosen: beyond the 3 cm avoidance range")

    def saturate(self, wheels: NDArray[np.float64]) -> NDArray[np.float64]:
        """Wheel speeds (rad/s) as the motors run them: commands beyond
        ``max_wheel_speed_rad_s`` either way run at that speed (the one speed limit, for the
        simulated arena, the batch engine and the radio bridge alike)."""
        limit = self.max_wheel_speed_rad_s
        return np.minimum(np.maximum(wheels, -limit), limit)

    @property
    def max_level(self) -> float:
        """Highest screen level the 16-bit ADC can represent."""
        return ADC_MAX / self.counts_per_level


DEFAULT_SPEC = RobotSpec()
