"""An MP4 of a trial: the screen, the goals, every robot with its trail, sensors and state, the
sim time and the released count, drawn from the scene model with OpenCV.

Frame k shows sim time ``min(t0 + k * speedup / fps, t_end)`` for k = 0 ... n - 1 with
``n = ceil((t_end - t0) * fps / speedup) + 1``: the first frame is the trial's first row, the
last its last. Each frame shows the last trajectory row at or before its time.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from colcos_interfaces_py import names
from colcos_interfaces_py.screen import arena_to_screen
from colcos_view.errors import VideoError
from colcos_view.run_source import RunView, screen_key
from colcos_view.scene import FREE_GOAL_RGB, STATE_RGB, Scene, scene_at

SPEEDUP = 10.0  # sim seconds per video second
FPS = 30.0
WIDTH_PX = 960  # video width; the height keeps the screen's aspect
FOURCC = "mp4v"  # MPEG-4 part 2: written by opencv-python-headless's bundled FFmpeg
# The scene's colours in OpenCV's order (BGR).
STATE_BGR = {state: rgb[::-1] for state, rgb in STATE_RGB.items()}
GOAL_BGR = FREE_GOAL_RGB[::-1]


def frame_times(t0: float, t_end: float, speedup: float, fps: float) -> np.ndarray:
    """The sim time of every frame (see the module's doc)."""
    if not speedup > 0 or not math.isfinite(speedup):
        raise VideoError(f"speed-up {speedup!r}: expected a finite number > 0")
    if not fps > 0 or not math.isfinite(fps):
        raise VideoError(f"frame rate {fps!r}: expected a finite number > 0 (frames per s)")
    n = math.ceil(round((t_end - t0) * fps / speedup, 9)) + 1
    times: np.ndarray = np.minimum(t0 + np.arange(n) * (speedup / fps), t_end)
    return times


def video_size_check(width_px: int) -> None:
    if width_px < 16:
        raise VideoError(f"video width {width_px!r}: expected at least 16 pixels")


def video_size(view: RunView, width_px: int) -> tuple[int, int]:
    """(width, height) in pixels: ``width_px`` and the screen's aspect, both even."""
    video_size_check(width_px)
    arena = view.arena
    height = round(width_px * arena.pixels_y / arena.pixels_x)
    return width_px - width_px % 2, max(2, height - height % 2)


def draw(scene: Scene, screen_bgr: np.ndarray) -> np.ndarray:
    """``screen_bgr`` (the screen, resized to the video) with the scene drawn on it."""
    frame = screen_bgr.copy()
    h, w = frame.shape[:2]
    arena = scene.arena
    scale = np.array([w / arena.pixels_x, h / arena.pixels_y])

    def px(points: np.ndarray) -> np.ndarray:
        pixels: np.ndarray = np.rint(arena_to_screen(points, arena) * scale).astype(np.int32)
        return pixels

    metre = w / arena.width_m
    radius = max(2, round(scene.robot_radius_m * metre))
    for goal in scene.goals:
        cv2.circle(frame, tuple(px(goal.position)), radius + 2, GOAL_BGR, 1, cv2.LINE_AA)
    for robot in scene.robots:
        colour = STATE_BGR[robot.state]
        if len(robot.trail) > 1:
            cv2.polylines(frame, [px(robot.trail)], False, colour, 1, cv2.LINE_AA)
    for robot in scene.robots:
        colour = STATE_BGR[robot.state]
        centre = px(robot.pose[:2])
        cv2.circle(frame, tuple(centre), radius, colour, -1, cv2.LINE_AA)
        tip = robot.pose[:2] + scene.robot_radius_m * 1.6 * np.array(
            [math.cos(robot.pose[2]), math.sin(robot.pose[2])])
        cv2.line(frame, tuple(centre), tuple(px(tip)), colour, 2, cv2.LINE_AA)
        for point in px(robot.sensors):
            cv2.circle(frame, tuple(point), 1, (0, 0, 0), -1)
        cv2.putText(frame, str(names.robot_index(robot.name)), tuple(centre + radius + 2),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    text = f"t = {scene.time_s:6.1f} s   released {scene.released}/{len(scene.robots)}"
    cv2.putText(frame, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1,
                cv2.LINE_AA)
    return frame


def write_video(view: RunView, path: Path, speedup: float = SPEEDUP, fps: float = FPS,
                width_px: int = WIDTH_PX,
                progress: Callable[[int, int], None] | None = None) -> int:
    """Write the trial's MP4 to ``path``; returns the number of frames. ``progress`` gets
    (frames written, frames in all) as it goes."""
    times = view.path.times
    if len(times) == 0:
        raise VideoError("the trajectory has no rows: nothing to show")
    at = frame_times(float(times[0]), float(times[-1]), speedup, fps)
    size = video_size(view, width_px)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*FOURCC), fps, size)
    if not writer.isOpened():
        raise VideoError(f"{path}: OpenCV cannot write {FOURCC!r} video here")
    screens: dict[tuple[int, bytes, int], np.ndarray] = {}
    try:
        for k, t in enumerate(at):
            index = max(0, int(np.searchsorted(times, t + 1e-9, side="right")) - 1)
            key = screen_key(view, index)
            scene = scene_at(view, index, image=key not in screens)
            if scene.image is not None:
                screens[key] = cv2.resize(cv2.cvtColor(scene.image, cv2.COLOR_RGB2BGR), size,
                                          interpolation=cv2.INTER_AREA)
            writer.write(draw(scene, screens[key]))
            if progress is not None:
                progress(k + 1, len(at))
    finally:
        writer.release()
    return len(at)


def print_progress(label: str) -> Callable[[int, int], None]:
    """A progress callback printing a line to stderr at every 10 %."""
    last = [-1]

    def show(done: int, total: int) -> None:
        decile = done * 10 // total
        if decile > last[0]:
            last[0] = decile
            print(f"{label}: frame {done}/{total}", file=sys.stderr, flush=True)
    return show
