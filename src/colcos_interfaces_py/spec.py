"""The robot's physical description, shared by the simulator and the real-robot drivers.

Values are the paper's where it gives them (section III-A: 4 cm body, sensors 3 cm apart);
the rest are chosen and listed in docs/parameters.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Colour sensor j sits at Y+, X+, Y-, X- of the robot frame (paper Fig. 4); X+ is forward.
SENSOR_ANGLES_RAD = (math.pi / 2, 0.0, -math.pi / 2, math.pi)
SENSOR_COUNT = len(SENSOR_ANGLES_RAD)
# Channels of one sensor pixel in the rgba16 colour_sensors image.
RED, GREEN, BLUE, CLEAR = range(4)
ADC_MAX = 65535


@dataclass(frozen=True, kw_only=True)
class RobotSpec:
    """Geometry, drive and sensor model of one micro robot (SI units)."""

    radius_m: float = 0.02  # paper: 4 cm diameter circle
    sensor_offset_m: float = 0.015  # paper: 3 cm between opposite sensors
    wheel_radius_m: float = 0.01  # chosen
    wheel_base_m: float = 0.03  # chosen: distance between the wheels' contact points
    max_wheel_speed_rad_s: float = 10.0  # chosen: 10 cm/s at the rim
    counts_per_level: float = 128.0  # chosen: ADC counts per screen level (0-255)
    proximity_angles_rad: tuple[float, ...] = (math.radians(-40.0), 0.0, math.radians(40.0))
    proximity_half_width_rad: float = math.radians(20.0)  # each beam sees a +-20 deg cone
    proximity_range_m: float = 0.05  # surface to surface; farther reads +inf

    @property
    def max_level(self) -> float:
        """Highest screen level the 16-bit ADC can represent."""
        return ADC_MAX / self.counts_per_level


DEFAULT_SPEC = RobotSpec()
