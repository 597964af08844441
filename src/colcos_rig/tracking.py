"""Camera tracking of ArUco-marked robots: calibration layout, homography, poses, lost robots.

The screen shows four calibration markers at known pixels (:func:`calibration_corners_px`);
a camera frame of them gives the homography from camera pixels to the arena plane
(:func:`calibrate`). Each robot carries one marker, its top edge towards the robot's front;
its pose is the marker centre (the diagonals' intersection, mapped to the arena) and the
direction of its top edge. Plain Python (numpy, OpenCV), no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from colcos_interfaces_py.world import ArenaConfig
from colcos_interfaces_py import names
from colcos_interfaces_py.settings import from_mapping, setting
from colcos_rig.errors import CalibrationError, ConfigError

CALIBRATION_VERSION = 1


@dataclass(frozen=True, kw_only=True)
class CalibrationLayout:
    """Where the screen shows the four calibration markers (shared by display and tracker).

    Marker ``ids[k]`` sits at corner k of the screen, counter-clockwise from the arena
    origin: bottom-left (x = 0, y = 0), bottom-right, top-right, top-left of the image.
    """

    ids: tuple[int, int, int, int] = setting((0, 1, 2, 3), "marker IDs at the arena corners "
                                             "(0,0), (W,0), (W,H), (0,H)", lo=0, hi=999)
    size_px: int = setting(160, "side of each calibration marker in screen pixels "
                           "(black border included)", lo=16, hi=4096)
    margin_px: int = setting(60, "screen edge to the marker's outer edge, px (white quiet "
                             "zone drawn around it)", lo=0, hi=4096)
    quiet_px: int = setting(32, "white border around each marker, px (<= margin_px)",
                            lo=0, hi=4096)


@dataclass(frozen=True, kw_only=True)
class TrackerSettings:
    """Marker dictionary, robot marker size and timing of the tracker."""

    dictionary: str = setting("DICT_4X4_50", "OpenCV ArUco dictionary (cv2.aruco.DICT_*)")
    marker_size_m: float = setting(0.03, "side of a robot's marker (black border included)",
                                   lo=0.001, hi=1.0, source="chosen: fits a 4 cm robot")
    size_tolerance: float = setting(0.25, "accepted relative deviation of a detected marker's "
                                    "side from marker_size_m", lo=0.0, hi=1.0)
    lost_after_s: float = setting(0.5, "a robot not seen for this long (image time) is "
                                  "reported lost", lo=0.0, lo_open=True, hi=3600.0)
    marker_height_m: float = setting(0.0, "height of the robots' markers above the screen "
                                     "(parallax correction; needs camera_position_m)",
                                     lo=0.0, hi=1.0)
    camera_position_m: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), "camera centre in the arena frame (z up, > marker height); "
        "used only when marker_height_m > 0", lo=-100.0, hi=100.0)


@dataclass(frozen=True, kw_only=True)
class RigConfig:
    """The rig YAML: arena geometry, calibration layout, tracker settings, robot markers."""

    arena: ArenaConfig = field(default_factory=ArenaConfig)
    calibration: CalibrationLayout = field(default_factory=CalibrationLayout)
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    robots: tuple[tuple[str, int], ...] = ()

    def __post_init__(self) -> None:
        ids = self.calibration.ids
        if len(set(ids)) != 4:
            raise ConfigError(f"rig calibration.ids {list(ids)}: expected 4 different IDs")
        size = dictionary_size(self.tracker.dictionary)
        for marker in ids:
            if marker >= size:
                raise ConfigError(f"rig calibration.ids: marker {marker} is not in "
                                  f"{self.tracker.dictionary} (IDs 0 .. {size - 1})")
        seen: dict[int, str] = {}
        for robot, marker in self.robots:
            try:
                names.robot_index(robot)
            except ValueError as err:
                raise ConfigError(f"rig robots: {err}") from err
            if isinstance(marker, bool) or not isinstance(marker, int) or not 0 <= marker < size:
                raise ConfigError(f"rig robots.{robot} = {marker!r}: expected a marker ID "
                                  f"0 .. {size - 1} of {self.tracker.dictionary}")
            if marker in ids:
                raise ConfigError(f"rig robots.{robot} = {marker}: that ID is a calibration "
                                  f"marker ({list(ids)})")
            if marker in seen:
                raise ConfigError(f"rig robots.{robot} = {marker}: already {seen[marker]}'s")
            seen[marker] = robot
        layout = self.calibration
        if layout.quiet_px > layout.margin_px:
            raise ConfigError(f"rig calibration.quiet_px {layout.quiet_px} must be <= "
                              f"margin_px {layout.margin_px}")
        span = 2 * (layout.margin_px + layout.size_px)
        if span > min(self.arena.pixels_x, self.arena.pixels_y):
            raise ConfigError(f"rig calibration: two markers of {layout.size_px} px with "
                              f"margins {layout.margin_px} px do not fit a "
                              f"{self.arena.pixels_x}x{self.arena.pixels_y} screen")


def dictionary_size(name: str) -> int:
    """Number of markers of an ArUco dictionary name (error naming the valid ones)."""
    return int(get_dictionary(name).bytesList.shape[0])


def get_dictionary(name: str) -> cv2.aruco.Dictionary:
    """The predefined ArUco dictionary ``name``, e.g. ``DICT_4X4_50``."""
    if not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
        valid = ", ".join(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
        raise ConfigError(f"ArUco dictionary {name!r}: expected one of {valid}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def load_rig_config(data: Any, where: str = "rig") -> RigConfig:
    """RigConfig of a YAML mapping: sections arena, calibration, tracker, robots."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} = {data!r}: expected a mapping of sections")
    valid = ("arena", "calibration", "robots", "tracker")
    unknown = sorted(set(map(str, data)) - set(valid))
    if unknown:
        raise ConfigError(f"unknown key {where}.{unknown[0]}; valid keys of {where}: "
                          f"{', '.join(valid)}")
    robots = data.get("robots") or {}
    if not isinstance(robots, Mapping):
        raise ConfigError(f"{where}.robots = {robots!r}: expected a mapping robot_<n>: id")
    return RigConfig(arena=from_mapping(ArenaConfig, data.get("arena"), f"{where}.arena"),
                     calibration=from_mapping(CalibrationLayout, data.get("calibration"),
                                              f"{where}.calibration"),
                     tracker=from_mapping(TrackerSettings, data.get("tracker"),
                                          f"{where}.tracker"),
                     robots=tuple((str(k), v) for k, v in robots.items()))


def read_rig_config(path: Path | None) -> RigConfig:
    """RigConfig of a YAML file (defaults without one)."""
    if path is None:
        return load_rig_config({})
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"rig config {str(path)!r} cannot be read: {err}") from err
    return load_rig_config(data)


# --- screen geometry -------------------------------------------------------------------------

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


# --- homography and poses --------------------------------------------------------------------

def apply_homography(h: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points ``[..., 2]`` mapped through the 3x3 homography ``h``."""
    p = np.asarray(points, dtype=np.float64)
    q = p @ h[:, :2].T + h[:, 2]
    return q[..., :2] / q[..., 2:3]


def correct_parallax(points_m: np.ndarray, settings: TrackerSettings) -> np.ndarray:
    """Where the camera ray through screen-plane points meets the marker plane."""
    if settings.marker_height_m == 0.0:
        return points_m
    cam = np.asarray(settings.camera_position_m, dtype=np.float64)
    if cam[2] <= settings.marker_height_m:
        raise ConfigError(f"tracker.camera_position_m {list(cam)}: z must exceed "
                          f"marker_height_m {settings.marker_height_m}")
    scale = (cam[2] - settings.marker_height_m) / cam[2]
    return cam[:2] + (points_m - cam[:2]) * scale


def poses_from_corners(corners_m: np.ndarray) -> np.ndarray:
    """Poses ``[K, 3]`` (x, y, heading) of marker corners ``[K, 4, 2]`` in the arena plane."""
    c = np.asarray(corners_m, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(f"marker corners shape {c.shape} must be (K, 4, 2)")
    # Centre: intersection of the diagonals 0-2 and 1-3 (exact under perspective).
    d1, d2 = c[:, 2] - c[:, 0], c[:, 3] - c[:, 1]
    r = c[:, 1] - c[:, 0]
    det = d1[:, 0] * (-d2[:, 1]) - d1[:, 1] * (-d2[:, 0])
    t = (r[:, 0] * (-d2[:, 1]) - r[:, 1] * (-d2[:, 0])) / det
    centre = c[:, 0] + t[:, None] * d1
    # Heading: the mean "up" of the two sides and of the two rotated top/bottom edges.
    up = (c[:, 0] - c[:, 3]) + (c[:, 1] - c[:, 2])
    right = (c[:, 1] - c[:, 0]) + (c[:, 2] - c[:, 3])
    up = up + np.stack([-right[:, 1], right[:, 0]], axis=-1)
    return np.column_stack([centre, np.arctan2(up[:, 1], up[:, 0])])


def marker_sides_m(corners_m: np.ndarray) -> np.ndarray:
    """Mean side length ``[K]`` of markers ``[K, 4, 2]``."""
    c = np.asarray(corners_m, dtype=np.float64)
    return np.linalg.norm(c - np.roll(c, -1, axis=1), axis=-1).mean(axis=-1)


class MarkerDetector:
    """ArUco detection with contour-line corner refinement, on grey or colour frames.

    Contour refinement fits lines to the marker's edges; on blurred 30-40 px markers it was
    several times more accurate than SUBPIX (4 deg worst heading against 0.6, docs/rig.md).
    """

    def __init__(self, dictionary: str, *, large: bool = False) -> None:
        params = cv2.aruco.DetectorParameters()
        if large:  # the calibration markers (100+ px): corner sub-pixel search is better
            params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
            params.cornerRefinementWinSize = 5
        else:
            params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_CONTOUR
        self.detector = cv2.aruco.ArucoDetector(get_dictionary(dictionary), params)

    def detect(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(IDs ``[K]``, corners ``[K, 4, 2]`` in camera pixels) of the markers in a frame."""
        grey = to_grey(frame)
        corners, ids, _ = self.detector.detectMarkers(grey)
        if ids is None:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 4, 2))
        return ids.reshape(-1).astype(np.int64), np.asarray(corners, dtype=np.float64).reshape(
            -1, 4, 2)


def to_grey(frame: np.ndarray, order: str = "rgb") -> np.ndarray:
    """uint8 grey of an (H, W) or (H, W, 3) frame (channel ``order`` 'rgb' or 'bgr')."""
    if frame.dtype != np.uint8:
        raise ValueError(f"camera frame dtype {frame.dtype}: expected uint8")
    if frame.ndim == 2:
        return frame
    if frame.ndim == 3 and frame.shape[2] == 3:
        code = cv2.COLOR_RGB2GRAY if order == "rgb" else cv2.COLOR_BGR2GRAY
        return cv2.cvtColor(frame, code)
    raise ValueError(f"camera frame shape {frame.shape}: expected (H, W) or (H, W, 3)")


@dataclass(frozen=True)
class Calibration:
    """Camera pixels -> arena metres, from one frame of the calibration markers."""

    homography: np.ndarray  # 3x3, camera (column, row) -> arena (x, y) m
    image_size: tuple[int, int]  # camera frame (width, height) px
    rms_error_m: float  # residual of the 16 marker corners
    max_error_m: float

    def to_yaml(self) -> str:
        data = {"version": CALIBRATION_VERSION,
                "homography": [[float(v) for v in row] for row in self.homography],
                "image_width": int(self.image_size[0]), "image_height": int(self.image_size[1]),
                "rms_error_m": float(self.rms_error_m), "max_error_m": float(self.max_error_m)}
        return "# colcos-tracker calibration: camera pixels -> arena metres\n" + yaml.safe_dump(
            data, sort_keys=False)

    def save(self, path: Path) -> None:
        path.write_text(self.to_yaml(), encoding="utf-8")

    @classmethod
    def load(cls, path: Path) -> Calibration:
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as err:
            raise CalibrationError(f"calibration {str(path)!r} cannot be read: {err}") from err
        try:
            if data.get("version") != CALIBRATION_VERSION:
                raise CalibrationError(f"calibration {str(path)!r}: version "
                                       f"{data.get('version')!r}, expected "
                                       f"{CALIBRATION_VERSION}")
            h = np.array(data["homography"], dtype=np.float64)
            size = (int(data["image_width"]), int(data["image_height"]))
            rms, worst = float(data["rms_error_m"]), float(data["max_error_m"])
        except (AttributeError, KeyError, TypeError, ValueError) as err:
            raise CalibrationError(f"calibration {str(path)!r}: missing or bad key ({err}); "
                                   "expected version, homography (3x3), image_width, "
                                   "image_height, rms_error_m, max_error_m") from err
        if h.shape != (3, 3) or not np.isfinite(h).all() or abs(np.linalg.det(h)) < 1e-300:
            raise CalibrationError(f"calibration {str(path)!r}: homography {h.tolist()} is "
                                   "not a finite invertible 3x3 matrix")
        return cls(h, size, rms, worst)


def calibrate(frame: np.ndarray, config: RigConfig) -> Calibration:
    """The homography of a camera frame showing the four calibration markers."""
    ids, corners = MarkerDetector(config.tracker.dictionary, large=True).detect(frame)
    wanted = config.calibration.ids
    missing = [m for m in wanted if m not in ids.tolist()]
    if missing:
        raise CalibrationError(f"calibration markers {missing} not found in the frame (found "
                               f"IDs {sorted(ids.tolist())}); show them with colcos-display "
                               "-p calibration_markers:=true and check the camera sees all "
                               "four screen corners")
    repeated = [m for m in wanted if ids.tolist().count(m) > 1]
    if repeated:
        raise CalibrationError(f"calibration markers {repeated} found more than once")
    image = np.stack([corners[ids.tolist().index(m)] for m in wanted]).reshape(-1, 2)
    arena = screen_to_arena(calibration_corners_px(config.calibration, config.arena),
                            config.arena).reshape(-1, 2)
    h, _ = cv2.findHomography(image, arena, 0)
    if h is None:
        raise CalibrationError("the marker corners give no homography (degenerate view)")
    residual = np.linalg.norm(apply_homography(h, image) - arena, axis=-1)
    size = (int(frame.shape[1]), int(frame.shape[0]))
    return Calibration(h, size, float(np.sqrt(np.mean(residual ** 2))), float(residual.max()))


# --- the tracker -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Visibility:
    """What changed for one frame: robots newly lost and newly found again."""

    lost: tuple[str, ...]
    found: tuple[str, ...]


class Tracker:
    """Poses of the configured robots in camera frames; who is lost (image time)."""

    def __init__(self, config: RigConfig, calibration: Calibration) -> None:
        if not config.robots:
            raise ConfigError("rig robots is empty: give robots: {robot_1: <marker id>, ...}")
        self.config = config
        self.settings = config.tracker
        self.calibration = calibration
        self.detector = MarkerDetector(config.tracker.dictionary)
        self.robot_of = {marker: robot for robot, marker in config.robots}
        self.robots = [robot for robot, _ in config.robots]
        self.last_seen: dict[str, int | None] = {r: None for r in self.robots}
        self.lost: set[str] = set()
        self.start_ns: int | None = None
        self.rejected = {"duplicate": 0, "size": 0, "unknown_id": 0}

    def check_frame(self, frame: np.ndarray) -> None:
        """Refuse frames of another size than the calibration's."""
        size = (frame.shape[1], frame.shape[0])
        if size != self.calibration.image_size:
            raise CalibrationError(f"camera frame {size[0]}x{size[1]} px, but the calibration "
                                   f"is for {self.calibration.image_size[0]}x"
                                   f"{self.calibration.image_size[1]}; recalibrate")

    def poses(self, frame: np.ndarray) -> dict[str, tuple[float, float, float]]:
        """Pose (x, y, heading) of every configured robot whose marker is seen once, validly."""
        self.check_frame(frame)
        ids, corners = self.detector.detect(frame)
        if ids.size == 0:
            return {}
        corners_m = correct_parallax(apply_homography(self.calibration.homography, corners),
                                     self.settings)
        sides = marker_sides_m(corners_m)
        poses = poses_from_corners(corners_m)
        out: dict[str, tuple[float, float, float]] = {}
        counts = {int(m): int(n) for m, n in zip(*np.unique(ids, return_counts=True))}
        size, tol = self.settings.marker_size_m, self.settings.size_tolerance
        for k, marker in enumerate(ids.tolist()):
            robot = self.robot_of.get(marker)
            if robot is None:
                if marker not in self.config.calibration.ids:
                    self.rejected["unknown_id"] += 1
                continue
            if counts[marker] > 1:
                self.rejected["duplicate"] += 1
                continue
            if abs(sides[k] - size) > tol * size:
                self.rejected["size"] += 1
                continue
            out[robot] = (float(poses[k, 0]), float(poses[k, 1]), float(poses[k, 2]))
        return out

    def update(self, seen: set[str] | Mapping[str, Any], stamp_ns: int) -> Visibility:
        """Record who was seen at ``stamp_ns``; robots unseen for lost_after_s become lost."""
        if self.start_ns is None:
            self.start_ns = stamp_ns
        limit = round(self.settings.lost_after_s * 1e9)
        lost, found = [], []
        for robot in self.robots:
            if robot in seen:
                self.last_seen[robot] = stamp_ns
                if robot in self.lost:
                    self.lost.discard(robot)
                    found.append(robot)
                continue
            since = self.last_seen[robot]
            since = self.start_ns if since is None else since
            if robot not in self.lost and stamp_ns - since >= limit:
                self.lost.add(robot)
                lost.append(robot)
        return Visibility(tuple(lost), tuple(found))


def heading_error(a: float | np.ndarray, b: float | np.ndarray) -> np.ndarray:
    """Smallest signed difference ``a - b`` of two angles, in (-pi, pi]."""
    d = np.mod(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi
    return np.where(d == -math.pi, math.pi, d)
