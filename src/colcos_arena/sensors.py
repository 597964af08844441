"""Simulated sensors: four colour sensors under the robot and the front proximity beams."""

from __future__ import annotations

import numpy as np

from colcos_arena import neighbours
from colcos_arena.config import ArenaConfig, PheromoneConfig, Sensing
from colcos_arena.field import field, levels, screen_value
from colcos_arena.kinematics import wrap_angle
from colcos_arena.screen import pixel_of, snap_to_pixels, static_layer
from colcos_interfaces_py.spec import ADC_MAX, BLUE, GREEN, RED, SENSOR_ANGLES_RAD, RobotSpec

_SENSOR_ANGLES = np.array(SENSOR_ANGLES_RAD)


def sensor_points(poses: np.ndarray, spec: RobotSpec) -> np.ndarray:
    """World positions ``[..., 4, 2]`` of the four sensors (Y+, X+, Y-, X-) of poses ``[..., 3]``."""
    angle = poses[..., 2, None] + _SENSOR_ANGLES
    return poses[..., None, :2] + spec.sensor_offset_m * np.stack(
        [np.cos(angle), np.sin(angle)], axis=-1)


def colour_levels(points: np.ndarray, attractive: np.ndarray, repellent: np.ndarray,
                  repellent_active: np.ndarray, attractive_spec: PheromoneConfig,
                  repellent_spec: PheromoneConfig, arena: ArenaConfig, sensing: Sensing,
                  spec: RobotSpec) -> np.ndarray:
    """Screen levels ``[B, N, 4, 3]`` (R, G, B) under sensors at ``points[B, N, 4, 2]``.

    ``screen``: the 8-bit value of the pixel under the sensor, as the rig's sensors see it.
    ``analytic``: the raw field at the sensor's point (limited only by the ADC's range).
    """
    batch, robots = points.shape[:2]
    out = np.zeros((batch, robots, 4, 3))
    channels = [(BLUE, attractive, np.ones(attractive.shape[:2], dtype=bool), attractive_spec)]
    if repellent_spec.enabled:
        channels.append((RED, repellent, repellent_active, repellent_spec))
    if sensing is Sensing.SCREEN and (attractive == attractive[:1]).all():
        # The goals' layer is static: read the sensors' pixels straight off it.
        row, col = pixel_of(points, arena)
        out[..., BLUE] = static_layer(attractive[0], attractive_spec, arena)[row, col]
        channels = channels[1:]
    where = points if sensing is Sensing.ANALYTIC else snap_to_pixels(points, arena)
    flat = where.reshape(batch, robots * 4, 2)
    for channel, sources, active, pspec in channels:
        raw = levels(field(flat, sources, active, pspec)).reshape(batch, robots, 4)
        if sensing is Sensing.ANALYTIC:
            out[..., channel] = np.clip(raw, 0.0, spec.max_level)
        else:
            out[..., channel] = screen_value(raw)
    return out


def counts(colour: np.ndarray, spec: RobotSpec) -> np.ndarray:
    """Raw 16-bit counts ``[..., 4, 4]`` (R, G, B, clear) of levels ``[..., 4, 3]``."""
    rgb = np.clip(np.rint(colour * spec.counts_per_level), 0, ADC_MAX)
    clear = np.minimum(rgb[..., RED] + rgb[..., GREEN] + rgb[..., BLUE], ADC_MAX)
    return np.concatenate([rgb, clear[..., None]], axis=-1).astype(np.uint16)


def proximity(poses: np.ndarray, spec: RobotSpec, arena: ArenaConfig) -> np.ndarray:
    """Ranges ``[B, N, K]`` (surface to surface, m; +inf beyond range) of each front beam.

    A beam is a cone of +-half-width about its direction. It sees another robot whose centre
    lies inside the cone, and a wall along the cone's ray closest to the wall's normal.
    """
    beams = np.asarray(spec.proximity_angles_rad)
    hw = spec.proximity_half_width_rad
    r = spec.radius_m
    xy, th = poses[..., :2], poses[..., 2]
    batch, n = xy.shape[:2]
    # Robot j seen from robot i: only pairs whose gap can be within range matter.
    pairs = neighbours.within(xy, xy, spec.proximity_range_m + 2.0 * r, skip_self=True).compact()
    gap = np.maximum(np.sqrt(pairs.d2) - 2.0 * r, 0.0)
    bearing = wrap_angle(np.arctan2(-pairs.dy, -pairs.dx) - th.reshape(-1)[pairs.item])
    inside = np.abs(wrap_angle(bearing[:, None] - beams)) <= hw  # [pairs, K]
    ranges = np.full((batch * n, beams.size), np.inf)
    np.minimum.at(ranges, pairs.item, np.where(inside, gap[:, None], np.inf))

    # Walls x=0, x=W, y=0, y=H: only those within range of the robot's rim can be seen
    # (a beam's ray to a wall is never shorter than the wall's distance).
    normals = np.array([np.pi, 0.0, -np.pi / 2, np.pi / 2])
    dist = np.stack([xy[..., 0], arena.width_m - xy[..., 0], xy[..., 1],
                     arena.height_m - xy[..., 1]], axis=-1).reshape(-1, 4)  # [B * N, 4]
    robot, wall = np.nonzero(dist - r <= spec.proximity_range_m)
    rel_normal = wrap_angle(normals[wall] - th.reshape(-1)[robot])
    off = np.maximum(np.abs(wrap_angle(rel_normal[:, None] - beams)) - hw, 0.0)  # [walls, K]
    facing = off < np.pi / 2
    ray = dist[robot, wall][:, None] / np.where(facing, np.cos(off), 1.0)
    np.minimum.at(ranges, robot, np.where(facing, np.maximum(ray - r, 0.0), np.inf))
    ranges = ranges.reshape(batch, n, beams.size)
    return np.where(ranges > spec.proximity_range_m, np.inf, ranges)
