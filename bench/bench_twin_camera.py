"""The twin camera's frame rate against the tracker's on the same frames, as ratios in one run.

For each camera size (1280x720 and the twin's default) and robot count (6, 12): frames per
second of ``TwinCamera.render`` (the displayed surface warped into the camera, the robots
composited, blur and noise) and of the tracker's ``Tracker.poses`` on the frame it made.
The ratio render / tracker says how much of the tracker's pace the twin can feed from one
core; the render rate without blur and noise shows what those cost. Timings on a shared
machine are only meaningful as ratios.
Usage: ``.venv/bin/python bench/bench_twin_camera.py [--frames N]``.
"""

from __future__ import annotations

import argparse
import dataclasses

import cv2
import numpy as np

from colcos_rig.calibration import calibrate
from colcos_rig.markers import draw_calibration_markers
from colcos_rig.rig_config import load_rig_config
from colcos_rig.tracker import Tracker
from colcos_twin.camera import TwinCamera
from colcos_twin.config import CameraSettings

from bench_tracker import best_rate


def rates(settings: CameraSettings, robots: int, frames: int) -> tuple[float, float, float]:
    """(render, render without blur and noise, tracker) frames per second for ``robots``
    robots in view of ``settings``."""
    markers = {f"robot_{i}": 9 + i for i in range(1, robots + 1)}
    rig = load_rig_config({"robots": markers})
    camera = TwinCamera(settings, rig, seed=1)
    clean = TwinCamera(dataclasses.replace(settings, blur_sigma_px=0.0, noise_sigma=0.0), rig)
    arena = rig.arena
    screen = np.zeros((arena.pixels_y, arena.pixels_x, 3), dtype=np.uint8)
    screen[..., 2] = np.linspace(0, 255, arena.pixels_x, dtype=np.uint8)[None, :]
    shown = draw_calibration_markers(screen, rig.calibration, rig.tracker.dictionary, arena)
    calibration = calibrate(camera.render(shown, [], np.zeros((0, 3)), 0.0), rig)
    xs = np.linspace(0.1, 1.33, robots)
    poses = np.column_stack([xs, 0.4 + 0.3 * np.sin(7 * xs),
                             np.random.default_rng(1).uniform(-3, 3, robots)])
    names = list(markers)
    frame = camera.render(screen, names, poses, 0.0)
    tracker = Tracker(rig, calibration)
    assert len(tracker.poses(frame)) == robots, "not every robot found in the frame"
    return (best_rate(lambda: camera.render(screen, names, poses, 0.0), frames),
            best_rate(lambda: clean.render(screen, names, poses, 0.0), frames),
            best_rate(lambda: tracker.poses(frame), frames))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10)
    args = parser.parse_args()
    default = CameraSettings()
    small = dataclasses.replace(default, image_width_px=1280, image_height_px=720,
                                focal_px=default.focal_px * 1280 / default.image_width_px)
    print(f"{args.frames} frames a run, best of 3; OpenCV {cv2.__version__}, "
          f"{cv2.getNumThreads()} OpenCV threads; blur {default.blur_sigma_px} px, "
          f"noise {default.noise_sigma}")
    for settings in (small, default):
        for robots in (6, 12):
            render, clean, track = rates(settings, robots, args.frames)
            print(f"  {settings.image_width_px}x{settings.image_height_px} focal "
                  f"{settings.focal_px:6.1f} px, {robots:2d} robots: render {render:6.1f} "
                  f"frames/s (no blur/noise {clean:6.1f}), tracker {track:6.1f} frames/s, "
                  f"render / tracker = {render / track:.3f}")


if __name__ == "__main__":
    main()
