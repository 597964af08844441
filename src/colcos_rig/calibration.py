"""Camera calibration: the homography from camera pixels to the arena plane, and its YAML file.

A camera frame of the screen's four calibration markers gives the homography
(:func:`calibrate`); :class:`Calibration` saves and loads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray

from colcos_interfaces_py.screen import screen_to_arena
from colcos_rig.detection import MarkerDetector
from colcos_rig.errors import CalibrationError
from colcos_rig.markers import calibration_corners_px
from colcos_rig.rig_config import RigConfig

CALIBRATION_VERSION = 1


def apply_homography(h: np.ndarray, points: np.ndarray) -> NDArray[np.float64]:
    """Points ``[..., 2]`` mapped through the 3x3 homography ``h``."""
    p = np.asarray(points, dtype=np.float64)
    q: NDArray[np.float64] = p @ h[:, :2].T + h[:, 2]
    return q[..., :2] / q[..., 2:3]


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
