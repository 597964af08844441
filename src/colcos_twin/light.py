"""What the robots' sensors read: the displayed frame's light under the colour sensors and
the front IR beams' reflections, as raw counts of the telemetry.

Colour: the World's sensor points (``colcos_arena.sensors.sensor_points``) and its pixel
lookup (the pixel under each point, ``colcos_interfaces_py.screen.pixel_of``, as the arena's
screen sensing reads its own image), then the sensor response of ``SensorSettings``:
``raw = gain * level + dark + noise`` per channel. IR: the World's beam ranges
(``colcos_arena.sensors.proximity``) turned into counts by the inverse of the bridge's
``ProximityModel.ranges``: reflected ``s = ref_counts * (ref_m / r) ** 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_arena import sensors
from colcos_interfaces_py.screen import pixel_of
from colcos_interfaces_py.spec import ADC_MAX, SENSOR_COUNT, RobotSpec
from colcos_interfaces_py.world import ArenaConfig
from colcos_rig import frames
from colcos_rig.bridge import ProximityModel
from colcos_twin.config import SensorSettings
from colcos_twin.errors import TwinError


def screen_levels(frame: NDArray[np.uint8], poses: NDArray[np.float64], spec: RobotSpec,
                  arena: ArenaConfig) -> NDArray[np.float64]:
    """Levels ``[N, 4, 3]`` (0-255; R, G, B) of the displayed ``frame[H, W, 3]`` under the
    four sensors (Y+, X+, Y-, X-) of ``poses[N, 3]``."""
    shape = (arena.pixels_y, arena.pixels_x, 3)
    if frame.shape != shape or frame.dtype != np.uint8:
        raise TwinError(f"displayed frame {frame.shape} {frame.dtype}: expected {shape} uint8")
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise TwinError(f"poses of shape {poses.shape}: expected [N, 3]")
    row, col = pixel_of(sensors.sensor_points(poses, spec), arena)
    levels: NDArray[np.float64] = frame[row, col].astype(np.float64)
    return levels


def colour_counts(levels: NDArray[np.float64], settings: SensorSettings,
                  rng: np.random.Generator) -> NDArray[np.uint16]:
    """Raw counts ``[..., 3]`` of screen levels ``[..., 3]``: ``gain * level + dark`` plus
    Gaussian noise of ``noise_counts`` (drawn from ``rng`` only when it is > 0), rounded and
    clipped to 0 .. 65535."""
    raw = levels * np.array(settings.gain) + np.array(settings.dark)
    if settings.noise_counts > 0.0:
        raw = raw + rng.normal(0.0, settings.noise_counts, raw.shape)
    counts: NDArray[np.uint16] = np.clip(np.rint(raw), 0, ADC_MAX).astype(np.uint16)
    return counts


def reflected_counts(ranges: NDArray[np.float64], model: ProximityModel
                     ) -> NDArray[np.float64]:
    """Reflected IR signal (counts, not rounded) of beam ranges (m): ``ref_counts * (ref_m /
    r) ** 2``, the inverse of ``ProximityModel.ranges``; 0 for +inf (nothing in range)."""
    r = np.asarray(ranges, dtype=np.float64)
    with np.errstate(divide="ignore"):
        s = model.ref_counts * (model.ref_m / r) ** 2
    signal: NDArray[np.float64] = np.where(np.isfinite(r), s, 0.0)
    return signal


def ir_counts(ranges: NDArray[np.float64], ambient: int, model: ProximityModel
              ) -> tuple[NDArray[np.uint16], NDArray[np.uint16]]:
    """(emitter on, emitter off) counts ``[..., 3]`` in the telemetry's order (left, middle,
    right) of ranges ``[..., 3]`` at the spec's beams (-40, 0, +40 deg: right, middle,
    left). Off reads ``ambient``; on reads ambient plus the reflection, rounded, at most
    65535 (an obstacle closer than the reflection that fills the ADC reads farther)."""
    if np.shape(ranges)[-1:] != (3,):
        raise TwinError(f"beam ranges of shape {np.shape(ranges)}: expected [..., 3]")
    wire = np.asarray(ranges, dtype=np.float64)[..., ::-1]
    on = np.minimum(ambient + np.rint(reflected_counts(wire, model)), ADC_MAX)
    return on.astype(np.uint16), np.full(wire.shape, ambient, dtype=np.uint16)


@dataclass(frozen=True)
class Sensed:
    """One sensing of ``N`` robots: raw counts as their telemetry carries them."""

    colour: NDArray[np.uint16]  # [N, 4, 3] contract order (Y+, X+, Y-, X-), R, G, B
    ranges: NDArray[np.float64]  # [N, 3] the World's beam ranges (m, +inf: nothing)
    ir_on: NDArray[np.uint16]  # [N, 3] left, middle, right, emitter on
    ir_off: NDArray[np.uint16]  # [N, 3] the same, emitter off

    def telemetry(self, i: int, robot_id: int, system_time: int = 0) -> frames.Telemetry:
        """Robot ``i``'s telemetry record (colour in the wire's order front, back, left,
        right; ``frames.CONTRACT_FROM_WIRE``)."""
        wire: list[tuple[int, int, int]] = [(0, 0, 0)] * SENSOR_COUNT
        for j, w in enumerate(frames.CONTRACT_FROM_WIRE):
            r, g, b = (int(v) for v in self.colour[i, j])
            wire[w] = (r, g, b)
        on = self.ir_on[i].tolist()
        off = self.ir_off[i].tolist()
        return frames.Telemetry(robot_id=robot_id, system_time=system_time & 0xFFFFFFFF,
                                ir_on=(on[0], on[1], on[2]), ir_off=(off[0], off[1], off[2]),
                                colour=tuple(wire))


class Light:
    """The robots' sensors in the twin: colour from the displayed frame, IR from the bodies.

    ``rng`` (the twin's, ``np.random.default_rng(seed)``) draws the colour noise.
    """

    def __init__(self, spec: RobotSpec, arena: ArenaConfig, settings: SensorSettings,
                 rng: np.random.Generator) -> None:
        if len(spec.proximity_angles_rad) != 3:
            raise TwinError(f"the robot has 3 front IR sensors; the spec has "
                            f"{len(spec.proximity_angles_rad)} proximity beams")
        self.spec = spec
        self.arena = arena
        self.settings = settings
        self.rng = rng

    def sense(self, frame: NDArray[np.uint8], poses: NDArray[np.float64]) -> Sensed:
        """What robots at ``poses[N, 3]`` read on the displayed ``frame[H, W, 3]``."""
        levels = screen_levels(frame, poses, self.spec, self.arena)
        ranges = sensors.proximity(poses[None], self.spec, self.arena)[0]
        on, off = ir_counts(ranges, self.settings.ir_ambient_counts,
                            self.settings.ir_response)
        return Sensed(colour_counts(levels, self.settings, self.rng), ranges, on, off)
