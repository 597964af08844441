"""The twin's camera: a pinhole above the screen that films the displayed frame and the robots.

Geometry (:func:`cam_from_arena`): the camera centre is ``position_m`` in the arena frame
(z up, the screen is the plane z = 0). Untilted, it looks straight down with the image's
columns along arena +x and its rows along arena -y (the screen appears upright); the view
is then turned by ``tilt_deg`` about the arena's x axis (positive: looking towards +y) and
by ``yaw_deg`` about the vertical (positive: counter-clockwise seen from above). Pixels
follow OpenCV (pixel centres at integers, principal point at the image centre), as
``colcos_rig.synthetic`` does. A camera that does not see the whole screen, calibration
markers included, is refused (:func:`check_view`).

Frames (:class:`TwinCamera`) come from ``colcos_rig.synthetic.render_frame``: the displayed
surface warped into the camera, each robot's body and marker (the rig YAML's IDs and
dictionary) composited on top, blur and noise from the camera settings, noise drawn from a
stream of the twin's seed. A robot in a ``hidden`` interval is drawn without its marker.
Plain Python (numpy, OpenCV), no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.world import ArenaConfig
from colcos_rig import synthetic
from colcos_rig.rig_config import RigConfig, get_dictionary
from colcos_twin.config import CameraSettings, Hidden, TwinConfig
from colcos_twin.errors import TwinConfigError, TwinError

# The camera's noise stream: SeedSequence(twin seed, spawn_key=(CAMERA_STREAM,)).
CAMERA_STREAM = 1
CAMERA_STALL_S = 2.0  # a frame not published this long after its exposure is a stall


def rotation(settings: CameraSettings) -> NDArray[np.float64]:
    """3x3 rotation from arena axes to camera axes (OpenCV: x right, y down, z forward)."""
    t, y = math.radians(settings.tilt_deg), math.radians(settings.yaw_deg)
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(t), -math.sin(t)],
                     [0.0, math.sin(t), math.cos(t)]])
    yaw = np.array([[math.cos(y), -math.sin(y), 0.0], [math.sin(y), math.cos(y), 0.0],
                    [0.0, 0.0, 1.0]])
    down = np.diag([1.0, -1.0, -1.0])  # camera axes in arena coordinates, untilted
    arena_from_cam: NDArray[np.float64] = yaw @ tilt @ down
    return arena_from_cam.T


def intrinsics(settings: CameraSettings) -> NDArray[np.float64]:
    """3x3 camera matrix: focal length ``focal_px``, principal point at the image centre."""
    f = settings.focal_px
    return np.array([[f, 0.0, (settings.image_width_px - 1) / 2],
                     [0.0, f, (settings.image_height_px - 1) / 2], [0.0, 0.0, 1.0]])


def cam_from_arena(settings: CameraSettings) -> NDArray[np.float64]:
    """3x3 homography arena (x, y) m on the screen plane -> camera pixels (column, row).

    Its third output coordinate is the point's depth along the optical axis, in metres.
    """
    r = rotation(settings)
    centre = np.asarray(settings.position_m, dtype=np.float64)
    h: NDArray[np.float64] = intrinsics(settings) @ np.column_stack(
        [r[:, 0], r[:, 1], -r @ centre])
    return h


def screen_corners_m(arena: ArenaConfig) -> NDArray[np.float64]:
    """The screen's corners ``[4, 2]``: (0, 0), (W, 0), (W, H), (0, H) in metres."""
    return np.array([[0.0, 0.0], [arena.width_m, 0.0], [arena.width_m, arena.height_m],
                     [0.0, arena.height_m]])


def check_view(settings: CameraSettings, arena: ArenaConfig, where: str = "twin.camera"
               ) -> None:
    """Refuse (TwinConfigError) a camera below the screen or not seeing its four corners
    within the image's pixel centres (then the calibration markers are inside too)."""
    z = settings.position_m[2]
    if z <= 0.0:
        raise TwinConfigError(f"{where}.position_m[2] = {z!r}: expected > 0 (the camera "
                              "above the screen, which is the plane z = 0)")
    h = cam_from_arena(settings)
    corners = screen_corners_m(arena)
    seen = np.column_stack([corners, np.ones(4)]) @ h.T
    for (x, y), depth in zip(corners, seen[:, 2]):
        if depth <= 0.0:
            raise TwinConfigError(
                f"{where}: the screen corner ({x:g}, {y:g}) m is behind the camera "
                f"(position_m {list(settings.position_m)}, tilt_deg {settings.tilt_deg:g}, "
                f"yaw_deg {settings.yaw_deg:g}); expected the whole screen in view")
    w_px, h_px = settings.image_width_px, settings.image_height_px
    for (x, y), (col, row) in zip(corners, seen[:, :2] / seen[:, 2:3]):
        if not (0.0 <= col <= w_px - 1 and 0.0 <= row <= h_px - 1):
            raise TwinConfigError(
                f"{where}: the screen corner ({x:g}, {y:g}) m is at pixel ({col:.1f}, "
                f"{row:.1f}), outside the {w_px}x{h_px} image; expected the whole screen "
                "in view (raise position_m[2], lower focal_px or tilt_deg, or move the "
                "camera over the screen)")


def marker_dictionary(name: str, where: str = "rig tracker.dictionary"
                      ) -> cv2.aruco.Dictionary:
    """The ArUco dictionary the robots' markers are drawn from (TwinConfigError naming the
    key and the valid names)."""
    try:
        return get_dictionary(name)
    except ConfigError as err:
        raise TwinConfigError(f"{where} = {name!r}: {err}") from err


def hidden_at(hidden: Sequence[Hidden], now_s: float) -> frozenset[str]:
    """Robots whose marker is hidden at ``now_s`` (``from_s <= now_s < from_s + for_s``)."""
    return frozenset(h.robot for h in hidden if h.from_s <= now_s < h.from_s + h.for_s)


class TwinCamera:
    """Frames of the emulated camera: the displayed surface and the robots at their poses."""

    def __init__(self, settings: CameraSettings, rig: RigConfig, *,
                 hidden: Sequence[Hidden] = (), seed: int = 0,
                 look: synthetic.RobotLook = synthetic.RobotLook()) -> None:
        check_view(settings, rig.arena)
        marker_dictionary(rig.tracker.dictionary)
        self.markers = dict(rig.robots)
        for k, h in enumerate(hidden):
            if h.robot not in self.markers:
                raise TwinConfigError(
                    f"twin.hidden[{k}].robot = {h.robot!r}: expected a robot of the rig "
                    f"YAML ({', '.join(self.markers) or 'none'})")
        if seed < 0:
            raise TwinConfigError(f"twin.seed = {seed!r}: expected an integer >= 0")
        self.settings = settings
        self.rig = rig
        self.hidden = tuple(hidden)
        self.look = look
        self.cam_from_arena = cam_from_arena(settings)
        self.image_size = (settings.image_width_px, settings.image_height_px)
        self.rng = np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed, spawn_key=(CAMERA_STREAM,))))

    @classmethod
    def from_config(cls, config: TwinConfig, rig: RigConfig) -> TwinCamera:
        """The camera of a twin YAML (camera, hidden, seed) over the rig YAML's screen."""
        return cls(config.camera, rig, hidden=config.hidden, seed=config.seed)

    def hidden_at(self, now_s: float) -> frozenset[str]:
        """Robots whose marker the camera does not see at ``now_s`` (twin wall time)."""
        return hidden_at(self.hidden, now_s)

    def render(self, surface: NDArray[np.uint8], robots: Sequence[str], poses: ArrayLike,
               now_s: float, grey: bool = False) -> NDArray[np.uint8]:
        """Camera frame ``[H, W, 3]`` uint8 RGB (``grey``: ``[H, W]``, a monochrome camera)
        of the displayed ``surface`` ``[H, W, 3]`` with ``robots[k]`` at ``poses[k]`` (x, y,
        heading), markers hidden as at ``now_s``."""
        arena = self.rig.arena
        if surface.shape != (arena.pixels_y, arena.pixels_x, 3) or surface.dtype != np.uint8:
            raise TwinError(f"displayed surface {surface.shape} {surface.dtype}: expected "
                            f"({arena.pixels_y}, {arena.pixels_x}, 3) uint8")
        p = np.asarray(poses, dtype=np.float64)
        if p.shape != (len(robots), 3):
            raise TwinError(f"poses shape {p.shape}: expected ({len(robots)}, 3) for robots "
                            f"{list(robots)}")
        hidden = self.hidden_at(now_s)
        ids: list[int | None] = []
        for robot in robots:
            if robot not in self.markers:
                raise TwinConfigError(f"robot {robot!r} has no marker in the rig YAML "
                                      f"(robots: {', '.join(self.markers) or 'none'})")
            ids.append(None if robot in hidden else self.markers[robot])
        return synthetic.render_frame(
            surface, arena, self.cam_from_arena, self.image_size, p, ids,
            self.rig.tracker.dictionary, self.look, self.settings.blur_sigma_px,
            self.settings.noise_sigma, self.rng, grey=grey)
