"""Camera tracking of ArUco-marked robots: poses from camera frames, lost robots.

A robot's pose is its marker's centre (the diagonals' intersection, mapped to the arena)
and the direction of the marker's top edge. Plain Python (numpy, OpenCV), no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Container
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_rig.calibration import Calibration, apply_homography
from colcos_rig.detection import MarkerDetector
from colcos_rig.errors import CalibrationError, ConfigError
from colcos_rig.rig_config import RigConfig, TrackerSettings


def correct_parallax(points_m: NDArray[np.float64], settings: TrackerSettings
                     ) -> NDArray[np.float64]:
    """Where the camera ray through screen-plane points meets the marker plane."""
    if settings.marker_height_m == 0.0:
        return points_m
    cam = np.asarray(settings.camera_position_m, dtype=np.float64)
    if cam[2] <= settings.marker_height_m:
        raise ConfigError(f"tracker.camera_position_m {list(cam)}: z must exceed "
                          f"marker_height_m {settings.marker_height_m}")
    scale: float = (cam[2] - settings.marker_height_m) / cam[2]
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
    sides: NDArray[np.float64] = np.linalg.norm(c - np.roll(c, -1, axis=1), axis=-1).mean(axis=-1)
    return sides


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

    def update(self, seen: Container[str], stamp_ns: int) -> Visibility:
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
