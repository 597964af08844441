"""The scene model (states, occupants, trails) and the trial video drawn from it."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from colcos_arena.trajectory import Trajectory
from colcos_interfaces_py.screen import arena_to_screen
from colcos_interfaces_py.world import load
from colcos_view import plot, scene, video
from colcos_view.errors import VideoError
from colcos_view.run_source import RobotEvents, RunView, load_run
from engine_runs import engine_run_dir


# --- the scene model ------------------------------------------------------------------------

@pytest.mark.parametrize("events, t, released, expected", [
    (RobotEvents(), 5.0, False, scene.MOVING),
    (RobotEvents(), 5.0, True, scene.RELEASED),  # a view without events: the flag
    (RobotEvents(stop_s=3.0, release_s=3.2), 2.8, False, scene.MOVING),
    (RobotEvents(stop_s=3.0, release_s=3.2), 3.0, False, scene.STOPPED),
    (RobotEvents(stop_s=3.0, release_s=3.2), 3.2, False, scene.RELEASED),
    (RobotEvents(stop_s=8.0), 9.0, False, scene.STOPPED),
    (RobotEvents(lost_s=4.0), 3.9, False, scene.MOVING),
    (RobotEvents(lost_s=4.0), 4.0, False, scene.UNRESPONSIVE),
    (RobotEvents(lost_s=4.0, rejoined_s=6.0), 5.0, False, scene.UNRESPONSIVE),
    (RobotEvents(lost_s=4.0, rejoined_s=6.0), 6.0, False, scene.MOVING),
    (RobotEvents(lost_s=4.0, release_s=2.0), 5.0, True, scene.UNRESPONSIVE),
])
def test_a_robots_state_follows_its_events(events: RobotEvents, t: float, released: bool,
                                           expected: str) -> None:
    assert scene.state_at(events, t, released) == expected


def _view(events: tuple[RobotEvents, ...] = ()) -> RunView:
    """Two robots for 3 s at 1 Hz on a 2-goal world with a small screen."""
    cfg = load(None, {"robots.count": 2, "arena.pixels_x": 143, "arena.pixels_y": 80})
    times = np.arange(4.0)
    poses = np.zeros((4, 2, 3))
    poses[:, 0, 0] = 0.2 + 0.1 * times  # robot_1 drives along x
    poses[:, 0, 1] = 0.3
    poses[:, 1, :2] = [0.9, 0.41]  # robot_2 stands near goal 1
    released = np.zeros((4, 2), dtype=bool)
    released[2:, 1] = True
    goals = np.array([[0.5, 0.4], [0.9, 0.4]])
    return RunView(cfg.arena, cfg.attractive, cfg.repellent, goals,
                   Trajectory(times, poses, released), "test", events=events)


def test_the_scene_holds_poses_trails_occupants_and_the_released_count() -> None:
    view = _view()
    before, after = scene.scene_at(view, 1, image=False), scene.scene_at(view, 3, trail_s=1.5)
    assert before.image is None and after.image is not None
    assert after.image.shape == (80, 143, 3)
    assert [r.state for r in before.robots] == [scene.MOVING, scene.MOVING]
    assert [r.state for r in after.robots] == [scene.MOVING, scene.RELEASED]
    assert (before.released, after.released) == (0, 1)
    assert [g.occupant for g in before.goals] == [None, None]
    assert [g.occupant for g in after.goals] == [None, "robot_2"]  # the nearest goal
    np.testing.assert_array_equal(after.robots[0].pose, [0.5, 0.3, 0.0])
    np.testing.assert_allclose(after.robots[0].trail, [[0.4, 0.3], [0.5, 0.3]])  # t 2, 3
    assert before.robots[0].trail.shape == (2, 2)  # t 0, 1: the trail starts at the start
    np.testing.assert_allclose(after.robots[0].sensors,
                               [[0.5, 0.315], [0.515, 0.3], [0.5, 0.285], [0.485, 0.3]],
                               atol=1e-12)
    assert after.time_s == 3.0 and after.robot_radius_m == 0.02


def test_the_referee_goal_of_result_json_names_the_occupant() -> None:
    events = (RobotEvents(), RobotEvents(release_s=2.0, goal=0))
    got = scene.scene_at(_view(events), 3, image=False)
    assert [g.occupant for g in got.goals] == ["robot_2", None]


# --- frames -------------------------------------------------------------------------------

@pytest.mark.parametrize("t0, t_end, speedup, fps, expected", [
    (0.0, 0.0, 10.0, 30.0, [0.0]),  # a single row: one frame
    (0.0, 1.0, 10.0, 30.0, [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]),
    (2.0, 3.0, 1.0, 2.0, [2.0, 2.5, 3.0]),
    (0.0, 1.1, 1.0, 2.0, [0.0, 0.5, 1.0, 1.1]),  # the last frame is the end
])
def test_frame_times_start_at_the_first_row_and_end_at_the_last(
        t0: float, t_end: float, speedup: float, fps: float, expected: list[float]) -> None:
    np.testing.assert_allclose(video.frame_times(t0, t_end, speedup, fps), expected)


def test_a_minute_at_ten_times_and_30_fps_is_181_frames() -> None:
    assert len(video.frame_times(0.0, 60.0, 10.0, 30.0)) == 181


@pytest.mark.parametrize("speedup, fps, message", [
    (0.0, 30.0, "speed-up 0.0: expected a finite number > 0"),
    (-2.0, 30.0, "speed-up -2.0: expected a finite number > 0"),
    (math.inf, 30.0, "speed-up inf: expected a finite number > 0"),
    (10.0, 0.0, "frame rate 0.0: expected a finite number > 0 (frames per s)"),
    (10.0, math.nan, "frame rate nan: expected a finite number > 0 (frames per s)"),
])
def test_bad_rates_are_refused_by_value(speedup: float, fps: float, message: str) -> None:
    with pytest.raises(VideoError) as err:
        video.frame_times(0.0, 1.0, speedup, fps)
    assert str(err.value) == message


# --- a video of a real trial --------------------------------------------------------------

@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = engine_run_dir(tmp_path_factory.mktemp("run"), {
        "robots.count": 2, "arena.pixels_x": 384, "arena.pixels_y": 216}, 120.0, 6)
    assert load_run(out).path.released[-1].all()  # a success: both released at the end
    return out


def _frames(path: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            return frames
        frames.append(frame)


def _patch(frame: np.ndarray, view: RunView, xy: np.ndarray) -> np.ndarray:
    """Mean BGR of the 3x3 pixels at arena point ``xy`` of a frame as wide as the screen."""
    col, row = np.rint(arena_to_screen(xy, view.arena)).astype(int)
    return frame[row - 1:row + 2, col - 1:col + 2].reshape(-1, 3).mean(axis=0)


def test_the_video_shows_the_robots_at_their_first_and_last_poses(run_dir: Path,
                                                                   tmp_path: Path) -> None:
    view = load_run(run_dir)
    out = tmp_path / "trial.mp4"
    seen: list[tuple[int, int]] = []
    n = video.write_video(view, out, speedup=20.0, fps=10.0, width_px=384,
                          progress=lambda done, total: seen.append((done, total)))
    duration = float(view.path.times[-1] - view.path.times[0])
    assert n == math.ceil(round(duration * 10.0 / 20.0, 9)) + 1
    assert seen[0] == (1, n) and seen[-1] == (n, n) and len(seen) == n
    frames = _frames(out)
    assert len(frames) == n and frames[0].shape == (216, 384, 3)
    first, last = view.path.poses[0], view.path.poses[-1]
    assert np.hypot(*(first[:, :2] - last[:, :2]).T).min() > 0.06  # every robot moved away
    for i in range(2):
        assert _patch(frames[0], view, first[i, :2]).min() > 200  # moving: white
        released = _patch(frames[-1], view, last[i, :2])  # released: green
        assert released[1] > 150 and released[0] < 110 and released[2] < 110
        assert _patch(frames[-1], view, first[i, :2]).min() < 200  # gone from the start


def test_colcos_plot_video_writes_trial_mp4_beside_the_figures(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "figs"
    assert plot.main([str(run_dir), "-o", str(out), "--video", "--speedup", "60", "--fps", "4",
                      "--video-width", "192"]) == 0
    view = load_run(run_dir)
    expected = len(video.frame_times(float(view.path.times[0]), float(view.path.times[-1]),
                                     60.0, 4.0))
    frames = _frames(out / "trial.mp4")
    assert len(frames) == expected and frames[0].shape == (108, 192, 3)
    captured = capsys.readouterr()
    assert f"wrote {out / 'trial.mp4'}" in captured.out
    assert f"colcos-plot: {out / 'trial.mp4'}: frame {expected}/{expected}" in captured.err
    assert sorted(p.name for p in out.iterdir()) == ["heatmap.png", "trajectories.png",
                                                     "trial.mp4"]


@pytest.mark.parametrize("args, message", [
    (["--speedup", "0"], "speed-up 0.0: expected a finite number > 0"),
    (["--fps", "-1"], "frame rate -1.0: expected a finite number > 0 (frames per s)"),
    (["--video-width", "8"], "video width 8: expected at least 16 pixels"),
])
def test_colcos_plot_refuses_bad_video_flags(run_dir: Path, args: list[str], message: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        plot.main([str(run_dir), "--video", *args])
    assert done.value.code == 2
    assert capsys.readouterr().err.endswith(f"colcos-plot: error: {message}\n")
