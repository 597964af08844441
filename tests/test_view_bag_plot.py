"""colcos-plot --bag: the figures of a run drawn from its bag (paths, screen, one robot's sensors).

The bags here are written in-process with the project's own writer, message for message as
the arena and a robot put them on the wire (codec encoders, CDR by rosbags' serializer:
rclpy's pads, docs/bag.md problem 4): for every step of a batch-engine trial, /clock, each
robot's tracked pose, robot_1's reading and its command; the screen image at step 0 and in
the step after each release (the arena re-renders before it publishes the next readings).
"""

from __future__ import annotations

from array import array
from pathlib import Path
from typing import Any

import cv2
import matplotlib.image
import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock

from colcos_experiments import engine
from colcos_arena import result, trajectory
from colcos_interfaces_py.world import WorldConfig, load
from paper_species import render
from colcos_interfaces_py.qos import Qos
from colcos_interfaces_py.screen import arena_to_screen
from colcos_bag.writer import BagWriter
from colcos_view import bag_source, plot, rerun_finished, run_figures, run_source, video
from colcos_interfaces_py import codec, names
from colcos_interfaces_py.settings import replace_path
from colcos_interfaces_py.spec import DEFAULT_SPEC

JAZZY = get_typestore(Stores.ROS2_JAZZY)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SEED = 6
# A 5 mm screen pixel keeps the images small (the figures do not depend on it).
WORLD = {"robots.count": 2, "arena.pixels_x": 286, "arena.pixels_y": 160}


def to_rosbags(msg: Any, typename: str) -> Any:
    """The rosbags message equal to an rclpy message (field by field)."""
    fields = {}
    for field, kind in msg.get_fields_and_field_types().items():
        value = getattr(msg, field)
        if "/" in kind and not kind.startswith("sequence"):
            package, name = kind.split("/")
            value = to_rosbags(value, f"{package}/msg/{name}")
        elif isinstance(value, array | np.ndarray):
            value = np.array(value)
        fields[field] = value
    return JAZZY.types[typename](**fields)


def cdr(msg: Any, typename: str) -> bytes:
    return bytes(JAZZY.serialize_cdr(to_rosbags(msg, typename), typename))


TYPES = {"/clock": "rosgraph_msgs/msg/Clock",
         names.PHEROMONE_IMAGE: "sensor_msgs/msg/Image",
         "/robot_1/tracked_pose": "geometry_msgs/msg/PoseStamped",
         "/robot_2/tracked_pose": "geometry_msgs/msg/PoseStamped",
         "/robot_1/colour_sensors": "sensor_msgs/msg/Image",
         "/robot_1/wheel_cmd": "sensor_msgs/msg/JointState"}


class Recording:
    """A bag being written: each message at a log time 1 us after the previous one."""

    def __init__(self, path: Path) -> None:
        self.writer = BagWriter(path)
        for topic, msgtype in TYPES.items():
            self.writer.add_topic(topic, msgtype, [Qos()])
        self.log_ns = 1_700_000_000_000_000_000

    def put(self, topic: str, msg: Any) -> None:
        self.log_ns += 1000
        self.writer.write(topic, self.log_ns, cdr(msg, TYPES[topic]))

    def close(self) -> None:
        self.writer.close()


@pytest.fixture(scope="module")
def config() -> WorldConfig:
    return replace_path(load(None, WORLD), "trial.t_out_s", 120.0, "world")


@pytest.fixture(scope="module")
def trial(config: WorldConfig) -> engine.BatchRun:
    run = engine.run(config, [SEED], record=True)
    steps = run.sim.release_step[0]
    assert run.sim.success[0] and 0 < steps[0] < steps[1]  # the case the checks below need
    return run


def readings(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """robot_1's raw colour counts ``[T, 4, 4]`` and wheel commands ``[T, 2]``, made up."""
    rng = np.random.default_rng(11)
    counts = rng.integers(0, 65536, size=(steps, 4, 4), dtype=np.uint16)
    commands = rng.uniform(-DEFAULT_SPEC.max_wheel_speed_rad_s,
                           DEFAULT_SPEC.max_wheel_speed_rad_s, size=(steps, 2))
    return counts, commands


MALFORMED_STEP = 7  # robot_1's reading of this step is rgb8 (rejected by the codec)


def write_run(out: Path, config: WorldConfig, run: engine.BatchRun, *,
              skip_pose: tuple[str, int] | None = None) -> Path:
    """result.json, trajectory.csv and bag/ of the trial, as deploy.sh --record leaves them."""
    result.write(result.trial_record(run.sim, 0), out)
    assert run.trajectory is not None
    path = trajectory.from_batch(run.trajectory, run.sim.release_step, config.dt)
    trajectory.write(path, out)
    sim = run.sim
    counts, commands = readings(len(path.times))
    rec = Recording(out / "bag")
    dt_ns = config.dt_ns
    for k in range(len(path.times)):
        stamp = k * dt_ns
        rec.put("/clock", Clock(clock=codec.time_msg(stamp)))
        if k == 0 or ((sim.release_step[0] >= 0) & (sim.release_step[0] == k - 1)).any():
            active = (sim.release_step[0] >= 0) & (sim.release_step[0] < k)
            image = render(sim.goals[0], sim.release_xy[0], active, config.attractive,
                           config.repellent, config.arena)
            rec.put(names.PHEROMONE_IMAGE, codec.encode_rgb_image(image, stamp))
        for i, robot in enumerate(path.robots):
            if skip_pose != (robot, k):
                rec.put(f"/{robot}/tracked_pose", codec.encode_pose(*path.poses[k, i], stamp))
        colour = codec.encode_colour_sensors(counts[k], stamp, "robot_1")
        if k == MALFORMED_STEP:
            colour.encoding = "rgb8"
        copies = 2 if k == 0 else 1  # the arena re-sends a first reading not yet answered
        for _ in range(copies):
            rec.put("/robot_1/colour_sensors", colour)
        if k != MALFORMED_STEP:
            rec.put("/robot_1/wheel_cmd", codec.encode_wheel_cmd(stamp, *commands[k]))
    rec.close()
    return out / "bag"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory, config: WorldConfig,
            trial: engine.BatchRun) -> Path:
    out = tmp_path_factory.mktemp("run")
    write_run(out, config, trial)
    return out


def _png(path: Path) -> np.ndarray:
    assert path.read_bytes()[:8] == PNG_MAGIC
    return matplotlib.image.imread(path)


# --- reading the bag -----------------------------------------------------------------------
def test_paths_from_the_bag_equal_the_trajectory_written(run_dir: Path,
                                                         config: WorldConfig) -> None:
    bag = bag_source.load_bag(run_dir / "bag")
    written = trajectory.read(run_dir)
    from_csv = run_source.load_run(run_dir)
    path = bag.view.path
    assert bag.dropped_stamps == 0
    assert path.times.tolist() == written.times.tolist()
    assert path.robots == ["robot_1", "robot_2"]
    np.testing.assert_array_equal(path.poses[..., :2], written.poses[..., :2])
    # The heading travels as a quaternion: what the codec decodes, within 1e-12 rad.
    headings = [[codec.decode_pose(codec.encode_pose(0.0, 0.0, h, 0))[2] for h in row]
                for row in written.poses[..., 2]]
    np.testing.assert_array_equal(path.poses[..., 2], headings)
    np.testing.assert_allclose(path.poses[..., 2], written.poses[..., 2], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(path.released, written.released)  # from result.json
    assert (bag.view.arena, bag.view.attractive, bag.view.repellent) == (
        config.arena, config.attractive, config.repellent)
    np.testing.assert_array_equal(bag.view.goals, from_csv.goals)
    assert bag.view.title == from_csv.title + " (from the bag)"


def test_screen_is_the_recorded_image_of_each_moment(run_dir: Path,
                                                     trial: engine.BatchRun) -> None:
    bag = bag_source.load_bag(run_dir / "bag").view
    rendered = run_source.load_run(run_dir)
    first, second = (int(s) for s in trial.sim.release_step[0])
    assert bag.screens is not None
    # The trial ends in the step of the second release: no image shows it.
    assert len(bag.path.times) == second + 1
    assert bag.screens.times.tolist() == [0.0, round((first + 1) * 0.2, 9)]
    # The arena renders a release in the step after it: the bag's screen at row k is the
    # screen rendered with the releases of rows < k.
    for k in (0, 1, first, first + 1, first + 2, second - 1, second):
        np.testing.assert_array_equal(run_source.screen_at(bag, k),
                                      run_source.screen_at(rendered, max(k - 1, 0)), err_msg=str(k))
    assert np.any(run_source.screen_at(bag, first + 1)[..., 0] > 0)
    assert not np.any(run_source.screen_at(bag, first)[..., 0])


def test_sensor_trace_has_every_reading_once_and_every_command(run_dir: Path) -> None:
    bag = bag_source.load_bag(run_dir / "bag")
    steps = len(bag.view.path.times)
    counts, commands = readings(steps)
    kept = [k for k in range(steps) if k != MALFORMED_STEP]
    trace = bag.trace
    assert trace.robot == "robot_1" and trace.malformed == 1
    assert trace.times.tolist() == [round(k * 0.2, 9) for k in kept]
    assert trace.levels.shape == (steps - 1, 4, 3)
    np.testing.assert_array_equal(trace.levels, counts[kept, :, :3] / 128.0)
    assert trace.command_times.tolist() == trace.times.tolist()
    np.testing.assert_array_equal(trace.commands, commands[kept])
    assert trace.release_time_s == run_source.load_run(run_dir).path.times[
        np.argmax(bag.view.path.released[:, 0])]


def test_a_missing_pose_leaves_out_that_stamp(tmp_path: Path, config: WorldConfig,
                                              trial: engine.BatchRun,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_run(tmp_path, config, trial, skip_pose=("robot_2", 5))
    run = bag_source.load_bag(bag)
    written = trajectory.read(tmp_path)
    assert run.dropped_stamps == 1
    assert run.view.path.times.tolist() == [t for k, t in enumerate(written.times.tolist())
                                            if k != 5]
    np.testing.assert_array_equal(run.view.path.poses[5:, :, :2], written.poses[6:, :, :2])
    assert plot.main(["--bag", str(bag), "-o", str(tmp_path / "figs")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [f"colcos-plot: {bag}: left out 1 pose stamps without every robot's pose",
                   f"colcos-plot: {bag}: left out 1 malformed readings or commands"]


# --- the command line ----------------------------------------------------------------------
def test_main_with_a_bag_writes_three_figures_without_rendering(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    def no_render(*args: object) -> None:
        raise AssertionError("the bag's screen is recorded, not rendered")

    monkeypatch.setattr(run_source, "render_layers", no_render)
    shown: list[np.ndarray] = []
    original = run_source.screen_at
    monkeypatch.setattr(run_figures, "screen_at", lambda view, k: shown.append(
        original(view, k)) or shown[-1])
    assert plot.main(["--bag", str(run_dir / "bag")]) == 0
    out = run_dir / "bag-plots"
    assert capsys.readouterr().out.splitlines() == [
        f"wrote {out / name}" for name in ("trajectories.png", "heatmap.png",
                                           "sensors_robot_1.png")]
    # 10 x 6 and 10 x 8 inches at 120 dpi
    assert _png(out / "trajectories.png").shape == (720, 1200, 4)
    assert _png(out / "heatmap.png").shape == (720, 1200, 4)
    assert _png(out / "sensors_robot_1.png").shape == (960, 1200, 4)
    view = bag_source.load_bag(run_dir / "bag").view
    assert view.screens is not None
    np.testing.assert_array_equal(shown[0], view.screens.images[-1])  # the end by default
    assert sorted(p.name for p in run_dir.iterdir()) == ["bag", "bag-plots", "result.json",
                                                         "trajectory.csv"]


def test_a_bags_video_shows_its_recorded_screens_without_rendering(
        run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def no_render(*args: object) -> None:
        raise AssertionError("the bag's screen is recorded, not rendered")

    monkeypatch.setattr(run_source, "render_layers", no_render)
    out = tmp_path / "v"
    assert plot.main(["--bag", str(run_dir / "bag"), "-o", str(out), "--video", "--speedup",
                      "40", "--fps", "5"]) == 0
    view = bag_source.load_bag(run_dir / "bag").view
    assert view.screens is not None
    times = view.path.times
    capture = cv2.VideoCapture(str(out / "trial.mp4"))
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    assert count == len(video.frame_times(float(times[0]), float(times[-1]), 40.0, 5.0))
    capture.set(cv2.CAP_PROP_POS_FRAMES, count - 1)
    ok, last = capture.read()
    assert ok
    # away from robots and text, the last frame is the last recorded screen (BGR, resized)
    screen = cv2.resize(cv2.cvtColor(view.screens.images[-1], cv2.COLOR_RGB2BGR),
                        last.shape[1::-1], interpolation=cv2.INTER_AREA)
    far = np.ones(last.shape[:2], dtype=bool)
    far[:30] = False  # the time line
    scale = np.array(last.shape[1::-1]) / [view.arena.pixels_x, view.arena.pixels_y]
    for xy in [*view.path.poses[-1, :, :2], *view.goals]:  # robots, labels, goal rings
        col, row = (int(v) for v in arena_to_screen(xy, view.arena) * scale)
        far[max(0, row - 30):row + 30, max(0, col - 30):col + 30] = False
    gap = np.abs(last.astype(int) - screen.astype(int))[far]
    assert gap.mean() < 4 and screen[far].max() > 100  # MPEG-4 loses a little; not black


def test_colcos_view_of_a_bag_logs_one_robots_sensors_and_commands(
        run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rerun as rr

    sent: dict[str, int] = {}
    original = rr.RecordingStream.send_columns

    def spy(self: Any, entity: str, indexes: Any, columns: Any, **kwargs: Any) -> None:
        sent[entity] = len(indexes[0].as_arrow_array())
        original(self, entity, indexes, columns, **kwargs)

    monkeypatch.setattr(rr.RecordingStream, "send_columns", spy)
    assert rerun_finished.main(["--bag", str(run_dir / "bag"), "--robot", "1", "--save",
                      str(tmp_path / "bag.rrd")]) == 0
    trace = bag_source.load_bag(run_dir / "bag", 1).trace
    readings, commands = len(trace.times), len(trace.command_times)
    assert readings > 0 and commands > 0
    assert sent == {**{f"/series/robot_1/sensors/{j}_{c}": readings
                       for j in range(4) for c in ("blue", "red")},
                    "/series/robot_1/wheels/left": commands,
                    "/series/robot_1/wheels/right": commands}


def test_main_at_and_robot_and_run(run_dir: Path, tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch,
                                   trial: engine.BatchRun) -> None:
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    bag = moved / "bag"
    bag.symlink_to(run_dir / "bag")
    assert plot.main(["--bag", str(bag), "-o", str(tmp_path / "x")]) == 2  # no result.json
    shown: list[np.ndarray] = []
    original = run_source.screen_at
    monkeypatch.setattr(run_figures, "screen_at", lambda view, k: shown.append(
        original(view, k)) or shown[-1])
    first = int(trial.sim.release_step[0, 0])
    figs = tmp_path / "figs"
    assert plot.main(["--bag", str(bag), "--run", str(run_dir), "--at",
                      repr((first + 1) * 0.2), "-o", str(figs)]) == 0
    view = bag_source.load_bag(run_dir / "bag").view
    assert view.screens is not None
    np.testing.assert_array_equal(shown[0], view.screens.images[1])  # after one release
    assert sorted(p.name for p in figs.iterdir()) == ["heatmap.png", "sensors_robot_1.png",
                                                      "trajectories.png"]


@pytest.mark.parametrize(("args", "message"), [
    (["--robot", "3"], "robot 3 must be in 1..2 (the robots of the bag)"),
    (["--robot", "2"], "holds no message on /robot_2/colour_sensors, /robot_2/wheel_cmd"),
], ids=["no-such-robot", "robot-not-recorded"])
def test_main_refuses_a_robot_the_bag_cannot_show(run_dir: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str],
                                                  args: list[str], message: str) -> None:
    assert plot.main(["--bag", str(run_dir / "bag"), "-o", str(tmp_path / "f"), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


def test_main_without_result_json_beside_the_bag_names_run(
        tmp_path: Path, run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    bag.symlink_to(run_dir / "bag")
    assert plot.main(["--bag", str(bag)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"colcos-plot: {tmp_path}: no result.json (give the run directory of bag {bag} "
        "with --run)")
    assert plot.main([str(bag)]) == 2  # a bag given as a run directory
    assert capsys.readouterr().err.strip() == (
        f"colcos-plot: {bag}: no result.json (a bag directory: use colcos-plot --bag {bag})")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


@pytest.mark.parametrize("args", [[], ["RUN", "--bag", "BAG"], ["RUN", "--robot", "2"],
                                  ["RUN", "--run", "R"]],
                         ids=["neither", "both", "robot-without-bag", "run-without-bag"])
def test_main_usage_errors_exit_2(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        plot.main(args)
    assert done.value.code == 2
    assert "colcos-plot: error:" in capsys.readouterr().err


# --- with ROS: a recorded deployment -------------------------------------------------------
def test_plot_of_a_recorded_deployment_equals_its_run_directory(procs, tmp_path):
    """deploy.sh --record, then colcos-plot --bag: the bag's paths are trajectory.csv's,
    its screens the rendered ones, robot_1's trace one reading and command per step.
    A 5 mm screen pixel: the 6 MB image makes recordings lossy (docs/bag.md, problem 2)."""
    import yaml
    from support import BIN
    from test_bag_record import deploy, expected_steps

    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump({"arena": {"pixels_x": 286, "pixels_y": 160},
                                     "robots": {"count": 2},
                                     "trial": {"t_out_s": 6.0, "seed": 3}}))
    out = tmp_path / "run"
    record = deploy(procs, out, "--config", str(world))
    steps = expected_steps(record)
    bag = bag_source.load_bag(out / "bag")
    written = trajectory.read(out)
    assert bag.dropped_stamps == 0 and bag.trace.malformed == 0
    path = bag.view.path
    assert path.times.tolist() == written.times.tolist() == [round(k * 0.2, 9)
                                                             for k in range(steps)]
    np.testing.assert_array_equal(path.poses[..., :2], written.poses[..., :2])
    np.testing.assert_allclose(path.poses[..., 2], written.poses[..., 2], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(path.released, written.released)
    rendered = run_source.load_run(out)
    for k in range(steps):
        np.testing.assert_array_equal(run_source.screen_at(bag.view, k),
                                      run_source.screen_at(rendered, max(k - 1, 0)), err_msg=str(k))
    assert bag.trace.times.tolist() == path.times.tolist()
    assert bag.trace.command_times.tolist() == path.times.tolist()
    assert np.all(np.abs(bag.trace.commands) <= DEFAULT_SPEC.max_wheel_speed_rad_s)
    done = procs.run([str(BIN / "colcos-plot"), "--bag", str(out / "bag"), "--robot", "2"], 60)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    figures = out / "bag-plots"
    assert done.stdout.splitlines() == [f"wrote {figures / name}" for name in (
        "trajectories.png", "heatmap.png", "sensors_robot_2.png")]
    assert _png(figures / "sensors_robot_2.png").shape == (960, 1200, 4)
