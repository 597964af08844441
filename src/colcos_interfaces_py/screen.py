"""Screen pixel geometry: arena metres <-> screen pixels.

Image row 0 is the arena's far edge (y = height): the image reads like a top view with y up.
Points on pixel edges (:func:`screen_to_arena`) place drawn markers; pixel centres
(:func:`pixel_centre`) are where the rendered image and the sensors read the field.
"""

from __future__ import annotations

import numpy as np

from colcos_interfaces_py.world import ArenaConfig


def pixel_of(points: np.ndarray, arena: ArenaConfig) -> tuple[np.ndarray, np.ndarray]:
    """(row, column) of the pixel under each point ``[..., 2]``, clipped to the screen."""
    px = arena.width_m / arena.pixels_x
    py = arena.height_m / arena.pixels_y
    col = np.floor(points[..., 0] / px)
    row = np.floor((arena.height_m - points[..., 1]) / py)
    col = np.minimum(np.maximum(col, 0), arena.pixels_x - 1)
    row = np.minimum(np.maximum(row, 0), arena.pixels_y - 1)
    return row.astype(np.int64), col.astype(np.int64)


def pixel_centre(row: np.ndarray, col: np.ndarray, arena: ArenaConfig) -> np.ndarray:
    """Arena position ``[..., 2]`` of pixel centres."""
    px = arena.width_m / arena.pixels_x
    py = arena.height_m / arena.pixels_y
    x, y = (col + 0.5) * px, arena.height_m - (row + 0.5) * py
    centres = np.empty(np.broadcast_shapes(x.shape, y.shape) + (2,))
    centres[..., 0] = x
    centres[..., 1] = y
    return centres


def pixel_axes(arena: ArenaConfig) -> tuple[np.ndarray, np.ndarray]:
    """x of every column's pixel centres ``[W]`` and y of every row's ``[H]``."""
    xs = pixel_centre(np.zeros(1, dtype=np.int64), np.arange(arena.pixels_x), arena)[..., 0]
    ys = pixel_centre(np.arange(arena.pixels_y), np.zeros(1, dtype=np.int64), arena)[..., 1]
    return xs, ys


def screen_to_arena(points_px: np.ndarray, arena: ArenaConfig) -> np.ndarray:
    """Arena metres ``[..., 2]`` of screen points ``[..., 2]`` (column, row; pixel edges)."""
    p = np.asarray(points_px, dtype=np.float64)
    x = p[..., 0] * arena.width_m / arena.pixels_x
    y = arena.height_m - p[..., 1] * arena.height_m / arena.pixels_y
    return np.stack([x, y], axis=-1)


def arena_to_screen(points_m: np.ndarray, arena: ArenaConfig) -> np.ndarray:
    """Inverse of :func:`screen_to_arena`."""
    p = np.asarray(points_m, dtype=np.float64)
    col = p[..., 0] * arena.pixels_x / arena.width_m
    row = (arena.height_m - p[..., 1]) * arena.pixels_y / arena.height_m
    return np.stack([col, row], axis=-1)
