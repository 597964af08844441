"""ArUco marker detection in camera frames (grey or colour), with corner refinement."""

from __future__ import annotations

import cv2
import numpy as np

from colcos_rig.rig_config import get_dictionary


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
