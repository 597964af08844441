"""trajectory.csv (recorder, write/read, the batch record) and colcos-plot on a run directory."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from colcos_experiments import engine
from colcos_arena import result, trajectory, placement
from colcos_interfaces_py.world import WorldConfig, load
from colcos_arena.trajectory import COLUMNS, PoseLog, Trajectory
from colcos_view import plot, run_source
from colcos_interfaces_py.settings import replace_path

HEADER = ",".join(COLUMNS) + "\n"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# --- the recorder and the file ------------------------------------------------------------

def test_recorder_keeps_one_row_per_time_the_last_add_wins() -> None:
    rec = PoseLog()
    first = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    rec.add(0.0, first, np.array([False, False]))
    rec.add(0.2, first + 1.0, np.array([False, False]))
    rec.add(0.2, first + 2.0, np.array([True, False]))  # a release during step 0.2
    rec.add(0.4, first + 3.0, np.array([True, True]))
    first[:] = -9.0  # the recorder took a copy
    got = rec.trajectory()
    assert got.times.tolist() == [0.0, 0.2, 0.4]
    base = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    np.testing.assert_array_equal(got.poses, [base, base + 2.0, base + 3.0])
    assert got.released.tolist() == [[False, False], [True, False], [True, True]]
    assert got.released.dtype == bool and got.robots == ["robot_1", "robot_2"]


def _random_trajectory(seed: int, steps: int = 7, robots: int = 3) -> Trajectory:
    rng = np.random.default_rng(seed)
    poses = rng.normal(size=(steps, robots, 3)) * rng.choice([1e-300, 1e-7, 1.0, 1e12],
                                                             size=(steps, robots, 3))
    poses[0, 0] = [0.1, 1.0 / 3.0, -np.pi]
    release = rng.integers(-1, steps, size=robots)
    released = (release >= 0) & (np.arange(steps)[:, None] >= release)
    return Trajectory(np.arange(steps) * 0.2, poses, released)


def test_write_read_round_trip_is_exact(tmp_path: Path) -> None:
    path_in = _random_trajectory(3)
    path = trajectory.write(path_in, tmp_path / "run")
    assert path == tmp_path / "run" / "trajectory.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == ",".join(COLUMNS) and len(lines) == 1 + 7 * 3
    assert lines[1] == "0.0,robot_1,0.1,0.3333333333333333,-3.141592653589793," + str(
        int(path_in.released[0, 0]))
    assert not list((tmp_path / "run").glob("*.tmp"))
    for source in (path, tmp_path / "run"):  # the file or its run directory
        back = trajectory.read(source)
        np.testing.assert_array_equal(back.poses, path_in.poses)  # floats written by repr
        np.testing.assert_array_equal(back.released, path_in.released)
        assert back.times.tolist() == [round(k * 0.2, 9) for k in range(7)]
        assert back.robots == ["robot_1", "robot_2", "robot_3"]


def test_from_batch_release_flags_follow_the_release_steps() -> None:
    rng = np.random.default_rng(1)
    record = rng.random((6, 2, 3, 3))
    release_steps = np.array([[-1, 2, 0], [5, -1, -1]])
    got = trajectory.from_batch(record, release_steps, 0.2, trial=1)
    np.testing.assert_array_equal(got.poses, record[:, 1])
    np.testing.assert_array_equal(got.times, np.arange(6) * 0.2)
    assert got.released.tolist() == [[False, False, False]] * 5 + [[True, False, False]]
    first = trajectory.from_batch(record, release_steps, 0.2)
    assert first.released.tolist() == [[False, False, True], [False, False, True]] + [
        [False, True, True]] * 4


def _write_csv(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "trajectory.csv"
    path.write_text(text, encoding="utf-8")
    return path


def test_read_of_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"no trajectory record.*trajectory\.csv"):
        trajectory.read(tmp_path)
    with pytest.raises(FileNotFoundError, match="elsewhere.csv: no trajectory record"):
        trajectory.read(tmp_path / "elsewhere.csv")


@pytest.mark.parametrize(("text", "message"), [
    ("time_s,robot,x_m,y_m,heading\n0.0,robot_1,0,0,0\n",
     (r"columns \['time_s', 'robot', 'x_m', 'y_m', 'heading'\], expected \['time_s', 'robot', "
      r"'x_m', 'y_m', 'heading_rad', 'released'\]")),
    ("", r"columns None, expected"),
    (HEADER, r"no rows"),
    (HEADER + "0.0,robot_1,0,0,0,0\n0.0,robot_3,0,0,0,0\n", r"robots \[1, 3\], expected 1\.\.2"),
    (HEADER + "0.0,robot_1,0,0,0,0\n0.0,robot_2,0,0,0,0\n0.2,robot_1,0,0,0,0\n",
     r"3 rows is not a whole number of steps of 2 robots"),
    (HEADER + "0.0,robot_1,0,0,0,0\n0.0,robot_2,0,0,0,0\n0.2,robot_2,0,0,0,0\n"
     "0.2,robot_1,0,0,0,0\n", r"each step must list robot_1\.\.robot_2 in order"),
    (HEADER + "0.0,rover_1,0,0,0,0\n", r"robot name 'rover_1'"),
], ids=["wrong-columns", "empty", "no-rows", "robot-missing", "incomplete-step",
        "out-of-order", "bad-name"])
def test_read_rejects_malformed_files(tmp_path: Path, text: str, message: str) -> None:
    path = _write_csv(tmp_path, text)
    with pytest.raises(ValueError, match=message) as err:
        trajectory.read(path)
    if "robot name" not in message:
        assert str(path) in str(err.value)  # the message names the file


def test_read_rejects_a_short_row(tmp_path: Path) -> None:
    path = _write_csv(tmp_path, HEADER + "0.0,robot_1,0.1,0.2,0.3,0\n0.2,robot_1,0.1\n")
    with pytest.raises(ValueError, match="trajectory.csv"):
        trajectory.read(path)


def test_read_rejects_a_long_row(tmp_path: Path) -> None:
    path = _write_csv(tmp_path, HEADER + "0.0,robot_1,0.1,0.2,0.3,0,7.5\n")
    with pytest.raises(ValueError, match="trajectory.csv"):
        trajectory.read(path)


# --- colcos-plot ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def config() -> WorldConfig:
    return replace_path(load(None, {"robots.count": 2}), "trial.t_out_s", 120.0, "world")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory,
            config: WorldConfig) -> tuple[Path, engine.BatchRun]:
    run = engine.run(config, [6], record=True)
    assert run.trajectory is not None
    out = tmp_path_factory.mktemp("run")
    result.write(result.trial_record(run.sim, 0), out)
    trajectory.write(trajectory.from_batch(run.trajectory, run.sim.release_step, config.dt), out)
    steps = run.sim.release_step[0]
    assert run.sim.success[0] and 0 < steps[0] < steps[1]  # the case the checks below need
    return out, run


def test_load_run_reads_the_world_and_the_path(run_dir: tuple[Path, engine.BatchRun],
                                               config: WorldConfig) -> None:
    out, run = run_dir
    view = run_source.load_run(out)
    assert view.arena == config.arena
    assert view.attractive == config.attractive and view.repellent == config.repellent
    np.testing.assert_array_equal(view.goals, placement.goal_positions(config))
    assert run.trajectory is not None
    np.testing.assert_array_equal(view.path.poses, run.trajectory[:, 0])
    end = int(run.sim.finish_step[0])
    assert view.path.times.tolist() == [round(k * config.dt, 9) for k in range(end + 1)]
    np.testing.assert_array_equal(view.path.released[-1], run.sim.released[0])
    assert view.title == f"seed 6, 2 robots: success, T_f = {end * config.dt:.1f} s"


def test_releases_at_gives_where_each_robot_was_when_released(
        run_dir: tuple[Path, engine.BatchRun]) -> None:
    out, run = run_dir
    view = run_source.load_run(out)
    first, second = (int(s) for s in run.sim.release_step[0])
    xy, active = run_source.releases_at(view, -1)
    assert active.tolist() == [True, True]
    np.testing.assert_array_equal(xy, run.sim.release_xy[0])
    xy, active = run_source.releases_at(view, (first + second) // 2)  # robot_1 released first
    assert active.tolist() == [True, False]
    np.testing.assert_array_equal(xy[0], run.sim.release_xy[0, 0])
    assert run_source.releases_at(view, first)[1].tolist() == [True, False]  # from its own row
    assert run_source.releases_at(view, first - 1)[1].tolist() == [False, False]
    assert run_source.releases_at(view, 0)[1].tolist() == [False, False]


def _spy_render(monkeypatch: pytest.MonkeyPatch) -> list[tuple[np.ndarray, np.ndarray]]:
    calls: list[tuple[np.ndarray, np.ndarray]] = []
    original = run_source.render_layers

    def spy(layers: list, t: float, arena: object) -> np.ndarray:
        repellent = layers[1]  # after the goals' attractive layer
        calls.append((repellent.sources[0].copy(), repellent.active[0].copy()))
        return original(layers, t, arena)

    monkeypatch.setattr(run_source, "render_layers", spy)
    return calls


def _png(path: Path) -> np.ndarray:
    assert path.read_bytes()[:8] == PNG_MAGIC
    return matplotlib.image.imread(path)


def test_main_writes_both_figures_and_at_picks_the_heat_map_time(
        run_dir: tuple[Path, engine.BatchRun], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    out, run = run_dir
    calls = _spy_render(monkeypatch)
    assert plot.main([str(out)]) == 0  # default: into the run directory, at the end
    printed = capsys.readouterr().out.splitlines()
    assert printed == [f"wrote {out / 'trajectories.png'}", f"wrote {out / 'heatmap.png'}"]
    end_traj, end_heat = _png(out / "trajectories.png"), _png(out / "heatmap.png")
    # 10 x 6 inches at 120 dpi
    assert end_traj.shape == (720, 1200, 4) and end_heat.shape == (720, 1200, 4)
    first, second = (int(s) for s in run.sim.release_step[0])
    at_s = (first + 1) * 0.2  # after the first release, before the second
    assert at_s < (second - 1) * 0.2
    assert plot.main([str(out), "--at", repr(at_s), "-o", str(tmp_path / "figs")]) == 0
    mid_heat = _png(tmp_path / "figs" / "heatmap.png")
    assert mid_heat.shape == (720, 1200, 4)
    np.testing.assert_array_equal(_png(tmp_path / "figs" / "trajectories.png"), end_traj)
    assert np.any(mid_heat != end_heat)
    assert [c[1].tolist() for c in calls] == [[True, True], [True, False]]
    np.testing.assert_array_equal(calls[0][0], run.sim.release_xy[0])
    np.testing.assert_array_equal(calls[1][0][0], run.sim.release_xy[0, 0])


def test_main_without_result_json_exits_2(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert plot.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"colcos-plot: {tmp_path}: no result.json (not a run directory?)"
    assert not list(tmp_path.iterdir())


def test_the_heat_map_of_an_evolving_world_is_the_arenas_image_at_that_time(
        tmp_path: Path) -> None:
    # result.json lists the species; the plot renders them at the row's time.
    cfg = load(None, {"robots.count": 2, "trial.t_out_s": 120.0, "repellent.half_life_s": 30.0,
                      "repellent.diffusion_m2_s": 1e-5,
                      "species": [{"name": "patch", "points": [[0.3, 0.2, 5.0]],
                                   "diffusion_m2_s": 1e-5}]})
    run = engine.run(cfg, [6], record=True)
    assert run.trajectory is not None and run.sim.released[0].any()
    result.write(result.trial_record(run.sim, 0), tmp_path)
    trajectory.write(trajectory.from_batch(run.trajectory, run.sim.release_step, cfg.dt),
                     tmp_path)
    view = run_source.load_run(tmp_path)
    assert [s.name for s in view.species] == ["patch"]
    assert (run_source.screen_at(view, -1) == run.sim.image(0)).all()


def test_the_heat_map_uses_the_recorded_release_times_not_the_first_released_row(
        tmp_path: Path) -> None:
    # The arena node's trajectory shows a release from the row after it, and an evaporating
    # repellent has faded by then: the release time comes from result.json.
    cfg = load(None, {"robots.count": 2, "trial.t_out_s": 120.0, "repellent.half_life_s": 5.0})
    run = engine.run(cfg, [6], record=True)
    assert run.trajectory is not None and run.sim.released[0].all()
    result.write(result.trial_record(run.sim, 0), tmp_path)
    # As the node records it: a row late, and a release in the last step in the final row.
    last = run.trajectory.shape[0] - 1
    late = np.where(run.sim.release_step >= 0, np.minimum(run.sim.release_step + 1, last), -1)
    trajectory.write(trajectory.from_batch(run.trajectory, late, cfg.dt), tmp_path)
    view = run_source.load_run(tmp_path)
    assert view.release_s == tuple(round(float(k) * cfg.dt, 9) for k in run.sim.release_step[0])
    assert (run_source.screen_at(view, -1) == run.sim.image(0)).all()
