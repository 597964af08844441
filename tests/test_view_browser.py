"""colcos-view in a real browser: headless Chromium opens the viewer's URL and its screenshot
shows the run's screen with the goals' blue, and every robot's marker in its state's colour,
where the run left them (pixel checks against the run's numbers, not a golden image)."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from browser import CHROMIUM, poll_screenshots
from engine_runs import engine_run_dir
from sockets import free_port
from colcos_interfaces_py.screen import arena_to_screen
from colcos_interfaces_py.world import ArenaConfig
from colcos_view import rerun_server, scene
from colcos_view.run_source import load_run
from support import BIN

if not CHROMIUM.is_file():
    if os.environ.get("CI"):
        raise RuntimeError(f"{CHROMIUM} is missing: .ci/run installs chromium-headless-shell")
    pytest.skip(f"no {CHROMIUM} (apt-get install chromium-headless-shell)",
                allow_module_level=True)

PIXELS = (286, 160)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three robots for 40 s (seed 2): two released, one goal still free."""
    return engine_run_dir(tmp_path_factory.mktemp("run"), {
        "robots.count": 3, "arena.pixels_x": PIXELS[0], "arena.pixels_y": PIXELS[1]}, 40.0, 2)


def _arena_rect(shot: np.ndarray) -> tuple[int, int, int, int] | None:
    """(x, y, w, h) of the largest pure-black region: the screen's background."""
    black = (shot.max(axis=2) <= 6).astype(np.uint8)
    count, _, stats, _ = cv2.connectedComponentsWithStats(black, connectivity=4)
    if count < 2:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h, area = (int(v) for v in stats[best])
    return (x, y, w, h) if area > 20_000 else None


def _disc(shot: np.ndarray, x: int, y: int, radius: int) -> np.ndarray:
    """The pixels ``[K, 3]`` within ``radius`` of (x, y)."""
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    inside = xx ** 2 + yy ** 2 <= radius ** 2
    return shot[y - radius:y + radius + 1, x - radius:x + radius + 1][inside].astype(int)


def _green(pixels: np.ndarray) -> bool:
    """Most of the pixels are the released colour (a label may cover the rest)."""
    r, g, b = pixels.T
    return bool(((g > 150) & (r < 120) & (b < 120)).mean() > 0.4)


def _white(pixels: np.ndarray) -> bool:
    return bool((pixels.min(axis=1) > 190).mean() > 0.4)


def _marker_px(rect: tuple[int, int, int, int]) -> int:
    """Half a robot's drawn radius (0.02 m) in screenshot pixels, at least 2."""
    return max(2, int(0.01 * rect[2] / ArenaConfig().width_m))


def test_the_browser_shows_the_screen_goals_and_robots_where_the_run_left_them(
        run_dir: Path, tmp_path: Path) -> None:
    run = load_run(run_dir)
    final = scene.scene_at(run, len(run.path.times) - 1, image=False)
    states = [r.state for r in final.robots]
    free = [g for g in final.goals if g.occupant is None]
    assert states.count(scene.RELEASED) == 2 and len(free) == 1  # the case checked below

    def to_shot(xy: np.ndarray, rect: tuple[int, int, int, int]) -> tuple[int, int]:
        col, row = arena_to_screen(np.asarray(xy), run.arena)
        x, y, w, h = rect
        return int(round(x + col / PIXELS[0] * w)), int(round(y + row / PIXELS[1] * h))

    def drawn(shot: np.ndarray) -> bool:
        rect = _arena_rect(shot)
        if rect is None or abs(rect[2] / rect[3] - PIXELS[0] / PIXELS[1]) > 0.05:
            return False
        x, y = to_shot(final.robots[states.index(scene.RELEASED)].pose[:2], rect)
        return _green(_disc(shot, x, y, _marker_px(rect)))

    web, grpc, devtools = free_port(), free_port(), free_port()
    proc = subprocess.Popen([str(BIN / "colcos-view"), str(run_dir), "--port", str(web),
                             "--grpc-port", str(grpc)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        assert proc.stdout is not None
        url = proc.stdout.readline().removeprefix("open ").strip()
        assert url == rerun_server.viewer_url("127.0.0.1", web, grpc)
        shot = poll_screenshots(url, devtools, drawn)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    cv2.imwrite(str(tmp_path / "screenshot.png"), shot[:, :, ::-1])  # to look at on failure
    rect = _arena_rect(shot)
    assert rect is not None, "no arena image in the screenshot"
    assert drawn(shot), "the released robot's green marker is not where it stands"
    metre = rect[2] / run.arena.width_m  # screenshot pixels per metre
    for robot in final.robots:
        x, y = to_shot(robot.pose[:2], rect)
        body = _disc(shot, x, y, _marker_px(rect))
        if robot.state == scene.RELEASED:
            assert _green(body), (robot.name, body.mean(axis=0))
        else:
            assert _white(body), (robot.name, body.mean(axis=0))  # moving: white
    # The free goal's attractive pheromone: blue around its marker (4 cm out, 8 directions).
    gx, gy = to_shot(free[0].position, rect)
    ring = [shot[int(round(gy + 0.04 * metre * np.sin(a))), int(round(gx + 0.04 * metre
                                                                       * np.cos(a)))]
            for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    r, g, b = np.median(np.array(ring, dtype=float), axis=0)
    assert b > 120 and b > r + 60 and b > g + 60, (r, g, b)
    marker = np.median(shot[gy - 1:gy + 2, gx - 1:gx + 2].reshape(-1, 3), axis=0)
    assert np.abs(marker - scene.FREE_GOAL_RGB).max() < 40, marker  # the free goal's marker
