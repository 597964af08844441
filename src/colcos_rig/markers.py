"""ArUco markers in the arena: the calibration markers on the screen, robot marker corners.

The screen shows four calibration markers at known pixels (:func:`calibration_corners_px`,
drawn by :func:`draw_calibration_markers`). Each robot carries one marker, its top edge
towards the robot's front (:func:`marker_corners_m`).
"""

from __future__ import annotations

import cv2
import numpy as np

from colcos_interfaces_py.world import ArenaConfig
from colcos_rig.rig_config import CalibrationLayout, get_dictionary


def calibration_corners_px(layout: CalibrationLayout, arena: ArenaConfig) -> np.ndarray:
    """Corners ``[4 markers, 4, 2]`` (column, row) of the calibration markers on the screen.

    Corner order is ArUco's (top-left, top-right, bottom-right, bottom-left of the upright
    marker); marker k is ``layout.ids[k]`` at the k-th arena corner.
    """
    s, m = layout.size_px, layout.margin_px
    w, h = arena.pixels_x, arena.pixels_y
    origins = [(m, h - m - s), (w - m - s, h - m - s), (w - m - s, m), (m, m)]
    square = np.array([[0, 0], [s, 0], [s, s], [0, s]], dtype=np.float64)
    return np.stack([square + np.array(o, dtype=np.float64) for o in origins])


def marker_corners_m(poses: np.ndarray, size_m: float) -> np.ndarray:
    """Arena corners ``[..., 4, 2]`` (ArUco order) of markers at poses ``[..., 3]``.

    The marker's top edge faces the robot's front (heading).
    """
    poses = np.asarray(poses, dtype=np.float64)
    c, th = poses[..., None, :2], poses[..., 2]
    f = np.stack([np.cos(th), np.sin(th)], axis=-1)[..., None, :] * size_m / 2
    left = np.stack([-np.sin(th), np.cos(th)], axis=-1)[..., None, :] * size_m / 2
    signs_f = np.array([1, 1, -1, -1], dtype=np.float64)[:, None]
    signs_l = np.array([1, -1, -1, 1], dtype=np.float64)[:, None]
    return c + signs_f * f + signs_l * left


def draw_calibration_markers(image: np.ndarray, layout: CalibrationLayout,
                             dictionary: str, arena: ArenaConfig) -> np.ndarray:
    """A copy of the screen image ``[H, W, 3]`` with the four calibration markers drawn."""
    if image.shape[:2] != (arena.pixels_y, arena.pixels_x):
        raise ValueError(f"screen image {image.shape[1]}x{image.shape[0]} px, expected "
                         f"{arena.pixels_x}x{arena.pixels_y} (the arena's pixels)")
    out = image.copy()
    cells = get_dictionary(dictionary).markerSize + 2
    for marker, corners in zip(layout.ids, calibration_corners_px(layout, arena)):
        col, row = corners[0].astype(int)
        q = layout.quiet_px
        s = layout.size_px
        out[row - q:row + s + q, col - q:col + s + q] = 255
        bits = cv2.aruco.generateImageMarker(get_dictionary(dictionary), marker, cells)
        big = cv2.resize(bits, (s, s), interpolation=cv2.INTER_NEAREST)
        out[row:row + s, col:col + s] = big[..., None]
    return out
