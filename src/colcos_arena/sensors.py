"""Simulated sensors: four colour sensors under the robot and the front proximity beams."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from colcos_arena import neighbours
from colcos_interfaces_py.world import ArenaConfig, PheromoneConfig, Sensing
from colcos_arena.field import levels, screen_value
from colcos_arena.kinematics import wrap_angle
from colcos_arena.pheromones import Layer, by_channel
from colcos_arena.screen import static_layer
from colcos_interfaces_py.screen import pixel_centre, pixel_of
from colcos_interfaces_py.spec import (
    ADC_MAX,
    BLUE,
    GREEN,
    RED,
    SENSOR_ANGLES_RAD,
    RobotSpec,
)

_SENSOR_ANGLES = np.array(SENSOR_ANGLES_RAD)
_WALL_NORMALS = np.array([np.pi, 0.0, -np.pi / 2, np.pi / 2])  # walls x=0, x=W, y=0, y=H


def sensor_points(poses: np.ndarray, spec: RobotSpec) -> np.ndarray:
    """World positions ``[..., 4, 2]`` of the four sensors (Y+, X+, Y-, X-) of poses ``[..., 3]``."""
    angle = poses[..., 2, None] + _SENSOR_ANGLES
    points = np.empty(angle.shape + (2,))
    points[..., 0] = np.cos(angle)
    points[..., 1] = np.sin(angle)
    points *= spec.sensor_offset_m
    points += poses[..., None, :2]
    return points


def layer_levels(points: np.ndarray, layers: Sequence[Layer], t: float | np.ndarray,
                 arena: ArenaConfig, sensing: Sensing, spec: RobotSpec) -> np.ndarray:
    """Screen levels ``[B, N, 4, 3]`` (R, G, B) under sensors at ``points[B, N, 4, 2]`` with
    the field of sim time ``t`` (or ``[B]``: each trial's); layers on the same channel add
    up. (In screen sensing the simulation passes the time of the image on the screen.)

    ``screen``: the 8-bit value of the pixel under the sensor, as the rig's sensors see it.
    ``analytic``: the raw field at the sensor's point (limited only by the ADC's range).
    """
    batch, robots = points.shape[:2]
    out = np.zeros((batch, robots, 4, 3))
    if sensing is Sensing.ANALYTIC:
        where = points
    else:
        row, col = pixel_of(points, arena)
        where = pixel_centre(row, col, arena)  # the centre of the pixel under each sensor
    flat = where.reshape(batch, robots * 4, 2)
    for channel, group in by_channel(layers).items():
        if sensing is Sensing.SCREEN and len(group) == 1:
            one = group[0]
            if one.fixed and not one.spec.evolves and (one.sources == one.sources[:1]).all():
                # The goals' layer is static: read the sensors' pixels straight off it.
                layer = static_layer(one.sources[0], one.spec, arena)
                out[..., channel] = layer.reshape(-1).take(row * layer.shape[1] + col)
                continue
        raw = levels(group[0].at(flat, t))
        for more in group[1:]:
            raw += levels(more.at(flat, t))
        raw = raw.reshape(batch, robots, 4)
        if sensing is Sensing.ANALYTIC:
            out[..., channel] = np.clip(raw, 0.0, spec.max_level)
        else:
            out[..., channel] = screen_value(raw)
    return out


def counts(colour: np.ndarray, spec: RobotSpec) -> np.ndarray:
    """Raw 16-bit counts ``[..., 4, 4]`` (R, G, B, clear) of levels ``[..., 4, 3]``."""
    rgb = np.rint(colour * spec.counts_per_level)
    np.minimum(np.maximum(rgb, 0, out=rgb), ADC_MAX, out=rgb)
    raw = np.empty(colour.shape[:-1] + (4,), dtype=np.uint16)
    raw[..., :3] = rgb
    raw[..., 3] = np.minimum(rgb[..., RED] + rgb[..., GREEN] + rgb[..., BLUE], ADC_MAX)
    return raw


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
    ranges = np.full((batch * n, beams.size), np.inf)
    if pairs.item.size:
        gap = np.maximum(np.sqrt(pairs.d2) - 2.0 * r, 0.0)
        bearing = wrap_angle(np.arctan2(-pairs.dy, -pairs.dx) - th.reshape(-1)[pairs.item])
        inside = np.abs(wrap_angle(bearing[:, None] - beams)) <= hw  # [pairs, K]
        np.minimum.at(ranges, pairs.item, np.where(inside, gap[:, None], np.inf))

    # Walls x=0, x=W, y=0, y=H: only those within range of the robot's rim can be seen
    # (a beam's ray to a wall is never shorter than the wall's distance).
    dist = np.empty((batch * n, 4))  # [B * N, 4]
    dist[:, 0] = xy[..., 0].reshape(-1)
    dist[:, 1] = arena.width_m - dist[:, 0]
    dist[:, 2] = xy[..., 1].reshape(-1)
    dist[:, 3] = arena.height_m - dist[:, 2]
    robot, wall = np.nonzero(dist - r <= spec.proximity_range_m)
    if robot.size:
        rel_normal = wrap_angle(_WALL_NORMALS[wall] - th.reshape(-1)[robot])
        off = np.maximum(np.abs(wrap_angle(rel_normal[:, None] - beams)) - hw, 0.0)  # [walls, K]
        facing = off < np.pi / 2
        ray = dist[robot, wall][:, None] / np.where(facing, np.cos(off), 1.0)
        seen = np.where(facing, np.maximum(ray - r, 0.0), np.inf)  # [walls, K]
        # A robot sees at most a few walls: its first one (rows in robot order), then the rest.
        first = np.ones(robot.size, dtype=bool)
        first[1:] = robot[1:] != robot[:-1]
        at = robot[first]
        ranges[at] = np.minimum(ranges[at], seen[first])
        if not first.all():
            np.minimum.at(ranges, robot[~first], seen[~first])
    ranges[ranges > spec.proximity_range_m] = np.inf
    return ranges.reshape(batch, n, beams.size)
