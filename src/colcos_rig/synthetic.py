"""Synthetic camera frames of the rig: the screen image and marked robots at known poses,
seen through a known perspective, with blur and noise (for tests, benchmarks, dry runs).

Camera coordinates are OpenCV's (pixel centres at integers); arena points are metres.
Robots are modelled as a dark 4 cm disc carrying a white square card with the marker
centred on it, its top edge towards the robot's front; a robot without a marker ID (None)
shows the blank card (a marker the camera cannot see).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from colcos_interfaces_py.world import ArenaConfig
from colcos_rig.rig_config import get_dictionary

_RES_M = 0.0001  # robot-top texture resolution (0.1 mm per texel)
_SUPERSAMPLE = 4


@dataclass(frozen=True, kw_only=True)
class RobotLook:
    """Appearance of a robot from above."""

    marker_size_m: float = 0.03
    card_margin_m: float = 0.0025  # white quiet zone around the marker
    body_radius_m: float = 0.02
    body_grey: int = 60
    card_grey: int = 235


def camera_homography(arena: ArenaConfig, quad_px: np.ndarray) -> np.ndarray:
    """3x3 arena (x, y) m -> camera pixels, mapping the arena corners (0,0), (W,0), (W,H),
    (0,H) to ``quad_px`` ``[4, 2]``."""
    corners = np.array([[0, 0], [arena.width_m, 0], [arena.width_m, arena.height_m],
                        [0, arena.height_m]], dtype=np.float64)
    return cv2.getPerspectiveTransform(corners.astype(np.float32),
                                       np.asarray(quad_px, dtype=np.float32)).astype(np.float64)


def arena_from_screen_index(arena: ArenaConfig) -> np.ndarray:
    """3x3 screen pixel index (column, row; centres at integers) -> arena metres."""
    sx, sy = arena.width_m / arena.pixels_x, arena.height_m / arena.pixels_y
    return np.array([[sx, 0.0, 0.5 * sx], [0.0, -sy, arena.height_m - 0.5 * sy],
                     [0.0, 0.0, 1.0]])


def robot_texture(marker_id: int | None, dictionary: str, look: RobotLook) -> np.ndarray:
    """Grey + alpha texture ``[N, N, 2]`` of a robot's top, marker upright (top = front);
    the blank card for ``marker_id`` None."""
    extent = max(look.body_radius_m, look.marker_size_m / 2 + look.card_margin_m) * 1.45
    n = round(2 * extent / _RES_M)
    grey = np.zeros((n, n), dtype=np.uint8)
    alpha = np.zeros((n, n), dtype=np.uint8)
    centre = (n / 2 - 0.5, n / 2 - 0.5)
    cv2.circle(grey, (n // 2, n // 2), round(look.body_radius_m / _RES_M), look.body_grey,
               -1, lineType=cv2.LINE_AA)
    cv2.circle(alpha, (n // 2, n // 2), round(look.body_radius_m / _RES_M), 255, -1,
               lineType=cv2.LINE_AA)
    half_card = round((look.marker_size_m / 2 + look.card_margin_m) / _RES_M)
    grey[n // 2 - half_card:n // 2 + half_card, n // 2 - half_card:n // 2 + half_card] = \
        look.card_grey
    alpha[n // 2 - half_card:n // 2 + half_card, n // 2 - half_card:n // 2 + half_card] = 255
    if marker_id is None:
        return np.stack([grey, alpha], axis=-1)
    bits = cv2.aruco.generateImageMarker(get_dictionary(dictionary), marker_id, 6)
    m = round(look.marker_size_m / _RES_M)
    marker = cv2.resize(bits, (m, m), interpolation=cv2.INTER_NEAREST)
    marker = np.where(marker > 127, look.card_grey, 0).astype(np.uint8)
    top = round(centre[0] + 0.5 - m / 2)
    grey[top:top + m, top:top + m] = marker
    return np.stack([grey, alpha], axis=-1)


def _arena_from_texture(pose: np.ndarray, n: int) -> np.ndarray:
    """3x3 texture index -> arena metres for a robot at ``pose`` (x, y, heading)."""
    x, y, th = pose
    up = np.array([np.cos(th), np.sin(th)])
    right = np.array([np.sin(th), -np.cos(th)])
    half = n * _RES_M / 2
    # Texel (col, row) centre: u = (col + .5) res - half (right), v = half - (row + .5) res (up).
    offset = np.array([x, y]) + right * (0.5 * _RES_M - half) + up * (half - 0.5 * _RES_M)
    return np.array([[right[0] * _RES_M, -up[0] * _RES_M, offset[0]],
                     [right[1] * _RES_M, -up[1] * _RES_M, offset[1]],
                     [0.0, 0.0, 1.0]])


def render_frame(screen_rgb: np.ndarray, arena: ArenaConfig, cam_from_arena: np.ndarray,
                 image_size: tuple[int, int], poses: np.ndarray,
                 marker_ids: Sequence[int | None],
                 dictionary: str, look: RobotLook = RobotLook(), blur_sigma_px: float = 0.8,
                 noise_sigma: float = 3.0, rng: np.random.Generator | None = None,
                 grey: bool = False) -> np.ndarray:
    """Camera frame ``[H, W, 3]`` uint8 (RGB) of the screen with robots at ``poses [K, 3]``
    carrying the markers ``marker_ids [K]`` (None: the blank card); with ``grey`` a
    monochrome camera's ``[H, W]`` frame (a third of the work: the screen converted to grey
    first, single-precision noise).

    Robots are composited with 4x4 supersampling (box filter), then the whole frame is
    blurred (Gaussian, ``blur_sigma_px``) and Gaussian noise of ``noise_sigma`` levels added.
    """
    w, h = image_size
    cam_from_screen = cam_from_arena @ arena_from_screen_index(arena)
    if grey:
        screen_rgb = cv2.cvtColor(screen_rgb, cv2.COLOR_RGB2GRAY)
    frame = cv2.warpPerspective(screen_rgb, cam_from_screen, (w, h), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=(20, 20, 20))
    frame = frame.astype(np.float32)
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    s = _SUPERSAMPLE
    for pose, marker_id in zip(poses, marker_ids):
        texture = robot_texture(marker_id, dictionary, look)
        n = texture.shape[0]
        reach = n * _RES_M / 2 * 1.5
        ring = pose[:2] + reach * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
        q = ring @ cam_from_arena[:, :2].T + cam_from_arena[:, 2]
        q = q[:, :2] / q[:, 2:3]
        x0, y0 = np.floor(q.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(q.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            continue  # outside the camera's view
        # Supersampled patch index p -> camera index (p + .5) / s - .5 + origin.
        cam_from_patch = np.array([[1 / s, 0, 0.5 / s - 0.5 + x0],
                                   [0, 1 / s, 0.5 / s - 0.5 + y0], [0, 0, 1.0]])
        patch_from_tex = np.linalg.inv(cam_from_patch) @ cam_from_arena @ _arena_from_texture(
            pose, n)
        size_hi = ((x1 - x0) * s, (y1 - y0) * s)
        hi = cv2.warpPerspective(texture, patch_from_tex, size_hi, flags=cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0))
        lo = cv2.resize(hi.astype(np.float32), (x1 - x0, y1 - y0),
                        interpolation=cv2.INTER_AREA)
        alpha = lo[..., 1] / 255.0 if grey else lo[..., 1:2] / 255.0
        # The texture is black where transparent, so its filtered grey is premultiplied.
        frame[y0:y1, x0:x1] = frame[y0:y1, x0:x1] * (1 - alpha) + (
            lo[..., 0] if grey else lo[..., 0:1])
    if blur_sigma_px > 0:
        frame = cv2.GaussianBlur(frame, (0, 0), blur_sigma_px)
    if noise_sigma > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        if grey:
            frame = frame + noise_sigma * rng.standard_normal(np.shape(frame), dtype=np.float32)
        else:
            frame = frame + rng.normal(0.0, noise_sigma, np.shape(frame)).astype(np.float32)
    return np.clip(np.rint(frame), 0, 255).astype(np.uint8)
