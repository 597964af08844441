"""Tracker throughput on 1920x1080 camera frames, as ratios to baselines timed in the same run.

Baselines on the same frame: (a) grey conversion + plain ``detectMarkers`` (default
parameters, no corner refinement), (b) PNG decode of the frame. Timings on a shared machine
are only meaningful as ratios. Usage: ``.venv/bin/python bench/bench_tracker.py [--frames N]``.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from colcos_interfaces_py.world import ArenaConfig
from colcos_rig import synthetic
from colcos_rig.calibration import calibrate
from colcos_rig.markers import draw_calibration_markers
from colcos_rig.rig_config import get_dictionary, load_rig_config
from colcos_rig.tracker import Tracker


def best_rate(fn, frames: int, repeats: int = 3) -> float:
    """Frames per second of ``fn`` (best of ``repeats`` runs of ``frames`` calls)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(frames):
            fn()
        best = min(best, time.perf_counter() - start)
    return frames / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--robots", type=int, default=12)
    args = parser.parse_args()
    arena = ArenaConfig()
    size = (1920, 1080)
    cam = synthetic.camera_homography(arena, np.array([[110, 1000], [1800, 1030],
                                                       [1840, 60], [80, 40]], dtype=float))
    robots = {f"robot_{i}": 9 + i for i in range(1, args.robots + 1)}
    config = load_rig_config({"robots": robots})
    screen = np.zeros((1080, 1920, 3), dtype=np.uint8)
    screen[..., 2] = np.linspace(0, 255, 1920, dtype=np.uint8)[None, :]
    shown = draw_calibration_markers(screen, config.calibration,
                                     config.tracker.dictionary, arena)
    calibration = calibrate(
        synthetic.render_frame(shown, arena, cam, size, np.zeros((0, 3)), [], "DICT_4X4_50"),
        config)
    rng = np.random.default_rng(1)
    xs = np.linspace(0.1, 1.33, args.robots)
    poses = np.column_stack([xs, 0.4 + 0.3 * np.sin(7 * xs), rng.uniform(-3, 3, args.robots)])
    frame = synthetic.render_frame(screen, arena, cam, size, poses, list(robots.values()),
                                   "DICT_4X4_50", blur_sigma_px=1.0, noise_sigma=3.0, rng=rng)
    tracker = Tracker(config, calibration)
    assert len(tracker.poses(frame)) == args.robots, "not every robot found in the frame"
    plain = cv2.aruco.ArucoDetector(get_dictionary("DICT_4X4_50"),
                                    cv2.aruco.DetectorParameters())
    png = cv2.imencode(".png", frame[..., ::-1])[1]

    rates = {
        "tracker (grey + detect + refine + homography + poses)": best_rate(
            lambda: tracker.poses(frame), args.frames),
        "baseline: cvtColor + plain detectMarkers": best_rate(
            lambda: plain.detectMarkers(cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)), args.frames),
        "baseline: PNG decode of the frame": best_rate(
            lambda: cv2.imdecode(png, cv2.IMREAD_COLOR), args.frames),
    }
    tracker_rate = rates["tracker (grey + detect + refine + homography + poses)"]
    print(f"{args.frames} frames 1920x1080, {args.robots} robots, OpenCV {cv2.__version__}, "
          f"{cv2.getNumThreads()} OpenCV threads")
    for name, rate in rates.items():
        print(f"  {name:55s} {rate:7.1f} frames/s   tracker / this = {tracker_rate / rate:.2f}")


if __name__ == "__main__":
    main()
