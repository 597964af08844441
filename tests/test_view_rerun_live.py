"""colcos-view --live: a 2-robot deployment recorded live for Rerun, the live server on
loopback, and the usage errors."""

from __future__ import annotations

import selectors
import signal
import subprocess
import time
import urllib.request
import warnings
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun.chunk
import yaml
from sensor_msgs.msg import Image, JointState

from colcos_arena import trajectory
from colcos_interfaces_py import codec, names, world
from colcos_interfaces_py.screen import arena_to_screen
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_robot import controller
from colcos_runtime import qos
from colcos_view import cli, rerun_log, rerun_server
from colcos_view.scene import STATE_RGB
from rosprobe import ThreadedParticipant
from sockets import descendants, free_port, listening
from support import BIN

# As tests/test_view_foxglove.py: two robots 8 cm from their goals, facing them (a trial of
# 10 steps); a small screen (less to render, send and compress than full HD).
QUICK_WORLD = {
    "robots": {"count": 2, "poses": [[0.525, 0.40, 0.0], [0.905, 0.40, 3.14159]]},
    "goals": {"grid": [2, 1]},
    "trial": {"t_out_s": 60.0},
    "arena": {"pixels_x": 286, "pixels_y": 160},
}
ROBOTS = ("robot_1", "robot_2")
# One participant can take up to Fast DDS's 3 s announcement period to discover another that
# a third already sees (measured here: the viewer 2.8 s after the probe, 1 start in 4).
DISCOVERY_S = 3.5
SCENE_TOPICS = [names.ARENA_STATUS, names.PHEROMONE_IMAGE,
                *(names.robot_topic(r, t) for r in ROBOTS
                  for t in (names.TRACKED_POSE, names.COLOUR_SENSORS))]


def _rgba(rgb: tuple[int, int, int]) -> int:
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def read_rrd(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    """Per entity, its rows on ``sim_time`` (ns, the components' values), in the order Rerun
    resolves them (time, then row id). Needs the file's footer: a closed recording."""
    rows: dict[str, list[tuple[int, bytes, dict[str, Any]]]] = defaultdict(list)
    for chunk in rerun.chunk.RrdReader(path).store().stream():
        batch = chunk.to_record_batch()
        if "sim_time" not in batch.schema.names:
            continue
        times = batch.column("sim_time").cast("int64").to_pylist()
        ids = batch.column("rerun.controls.RowId").to_pylist()
        parts = {n: batch.column(n).to_pylist() for n in batch.schema.names if ":" in n}
        for k, (t, row_id) in enumerate(zip(times, ids)):
            rows[chunk.entity_path].append((t, row_id, {n: v[k] for n, v in parts.items()}))
    return {e: [(t, v) for t, _, v in sorted(r, key=lambda x: x[:2])] for e, r in rows.items()}


def series(rows: dict[str, list[tuple[int, dict[str, Any]]]], entity: str
           ) -> tuple[np.ndarray, np.ndarray]:
    """(stamps ns, values) of a scalar time series."""
    got = rows[entity]
    return (np.array([t for t, _ in got], dtype=np.int64),
            np.array([v["Scalars:scalars"][0] for t, v in got]))


class Probe(ThreadedParticipant):
    """A participant of the test's domain, spun in a thread: reads the graph, and takes
    every robot's colour-sensor readings and robot_1's wheel commands (stamp: values)."""

    def __init__(self, domain: int) -> None:
        super().__init__("live_view_probe", domain)
        self.readings: dict[str, dict[int, np.ndarray]] = {r: {} for r in ROBOTS}
        self.commands: dict[int, tuple[float, float]] = {}
        for robot in ROBOTS:
            self.node.create_subscription(
                Image, names.robot_topic(robot, names.COLOUR_SENSORS),
                lambda m, r=robot: self.readings[r].setdefault(
                    codec.stamp_ns(m.header.stamp), codec.decode_colour_sensors(m)),
                qos.SENSOR_QOS)
        self.node.create_subscription(
            JointState, names.robot_topic(ROBOTS[0], names.WHEEL_CMD),
            lambda m: self.commands.setdefault(*_command(m)), qos.COMMAND_QOS)
        self.start()

    def viewer_listens(self, topic: str) -> bool:
        return any(i.node_name == names.LIVE_VIEW_NODE
                   for i in self.node.get_subscriptions_info_by_topic(topic))

    def wait(self, condition: Any, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, what
            time.sleep(0.1)



def _command(msg: JointState) -> tuple[int, tuple[float, float]]:
    stamp, left, right = codec.decode_wheel_cmd(msg)
    return stamp, (left, right)


@pytest.fixture
def probe(procs):
    taker = Probe(int(procs.env["ROS_DOMAIN_ID"]))
    try:
        yield taker
    finally:
        taker.close()


def test_the_live_recording_ends_where_the_run_ends(procs, probe, tmp_path: Path) -> None:
    world_file = tmp_path / "world.yaml"
    world_file.write_text(yaml.safe_dump(QUICK_WORLD), encoding="utf-8")
    out, rrd = tmp_path / "run", tmp_path / "live.rrd"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world_file),
                                  "--out", str(out)])  # waits for its robots
    viewer = procs.start("viewer", [str(BIN / "colcos-view"), "--live", "--save", str(rrd),
                                    "--world", str(world_file), "--sensors"])
    probe.wait(lambda: all(probe.viewer_listens(t) for t in SCENE_TOPICS), 30.0,
               "the viewer does not subscribe to the scene's topics")
    # robot_1 is there well before the trial starts (when robot_2 is), long enough for the
    # viewer to discover it: the viewer has its commands from the first. robot_2's first
    # commands may come before the viewer is matched to it.
    command_topic = names.robot_topic(ROBOTS[0], names.WHEEL_CMD)
    procs.start(ROBOTS[0], [str(BIN / "colcos-robot"), "--config", str(world_file),
                            "--ros-args", "-r", f"__ns:=/{ROBOTS[0]}"])
    probe.wait(lambda: probe.node.count_publishers(command_topic) == 1, 30.0,
               f"no publisher of {command_topic}")
    time.sleep(DISCOVERY_S)
    procs.start(ROBOTS[1], [str(BIN / "colcos-robot"), "--config", str(world_file),
                            "--ros-args", "-r", f"__ns:=/{ROBOTS[1]}"])
    assert arena.wait(timeout=120) == 0, arena.log_path.read_text()
    # The viewer drops its subscriptions once the arena's topics are gone; then it stops.
    probe.wait(lambda: not any(probe.viewer_listens(t) for t in SCENE_TOPICS), 10.0,
               "the viewer still subscribes to the arena's topics")
    viewer.send_signal(signal.SIGTERM)
    assert viewer.wait(timeout=30) == 0, viewer.log_path.read_text()

    rows = read_rrd(rrd)  # closed: RrdReader.store() refuses a file without its footer
    run = trajectory.read(out)
    config = world.load(world_file)
    stamps = np.unique(np.round(run.times * 1e9).astype(np.int64))  # one a step
    last_time, robots = rows["/arena/robots"][-1]
    assert last_time == stamps[-1]
    np.testing.assert_array_equal(
        np.array(robots["Points2D:positions"], dtype=np.float32),
        arena_to_screen(run.poses[-1, :, :2], config.arena).astype(np.float32))
    assert robots["Points2D:colors"] == [_rgba(STATE_RGB["released"])] * 2
    assert rows["/arena/labels/robots"][-1][1]["Points2D:labels"] == list(ROBOTS)
    assert rows["/series/released"][-1] == (last_time, {"Scalars:scalars": [2.0]})
    states = [v["TextLog:text"][0].split(": ") for _, v in rows["/log"]]
    assert {robot: state for robot, state in states} == dict.fromkeys(ROBOTS, "released")
    assert len(rows["/arena/screen"]) >= 1
    # Every reading of both robots and every command of robot_1, as the probe took them.
    for robot in ROBOTS:
        taken = probe.readings[robot]
        assert sorted(taken) == list(stamps)
        levels = controller.perceive(np.array([taken[t] for t in stamps]), DEFAULT_SPEC)
        base = f"/series/robot_{names.robot_index(robot)}/sensors"
        for j in range(4):
            for channel, colour in ((2, "blue"), (0, "red")):
                times, values = series(rows, f"{base}/{j}_{colour}")
                np.testing.assert_array_equal(times, stamps)
                np.testing.assert_array_equal(values, levels[:, j, channel])
    assert sorted(probe.commands) == list(stamps)
    for k, side in enumerate(("left", "right")):
        times, values = series(rows, f"/series/robot_1/wheels/{side}")
        np.testing.assert_array_equal(times, stamps)
        np.testing.assert_array_equal(values, [probe.commands[t][k] for t in stamps])
        assert values[-1] == 0.0  # released: held still


def _readline(proc: subprocess.Popen[str], timeout: float) -> str:
    assert proc.stdout is not None
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        assert sel.select(timeout), f"nothing on stdout within {timeout} s"
    return proc.stdout.readline()


def test_the_live_server_listens_on_loopback_only_and_serves_the_viewer(
        procs, tmp_path: Path) -> None:
    web, grpc = free_port(), free_port()
    with open(tmp_path / "viewer.err", "wb") as err:
        proc = subprocess.Popen([str(BIN / "colcos-view"), "--live", "--port", str(web),
                                 "--grpc-port", str(grpc)], env=procs.env,
                                stdout=subprocess.PIPE, stderr=err, text=True,
                                start_new_session=True)
    procs.started.append(proc)  # type: ignore[arg-type]
    url = rerun_server.viewer_url("127.0.0.1", web, grpc)
    assert _readline(proc, 30.0) == f"open {url}\n", (tmp_path / "viewer.err").read_text()
    deadline = time.monotonic() + 20
    while (found := listening(proc.pid)) != sorted([("127.0.0.1", web), ("127.0.0.1", grpc)]):
        assert time.monotonic() < deadline, found  # the gRPC port opens beside the web one
        time.sleep(0.2)
    with urllib.request.urlopen(url, timeout=10) as page:
        assert page.status == 200
        assert b"<html" in page.read().lower()
    assert _served(f"rerun+http://127.0.0.1:{grpc}/proxy", tmp_path / "served") == [
        rerun_log.APPLICATION]  # the node's recording reaches the server
    children = descendants(proc.pid) - {proc.pid}  # the rerun server
    assert children
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 0, (tmp_path / "viewer.err").read_text()
    assert [pid for pid in children if Path(f"/proc/{pid}").exists()] == []  # reaped


def _served(proxy: str, out: Path) -> list[str]:
    """The application ids of the recordings a gRPC proxy serves (``rerun download``, which
    follows the stream until stopped)."""
    binary = rerun_server.rerun_binary()
    assert binary is not None
    download = subprocess.Popen([str(binary), "download", proxy, "-o", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    found: list[str] = []
    try:
        deadline = time.monotonic() + 15
        while not found and time.monotonic() < deadline:
            time.sleep(0.3)
            for rrd in out.glob("*.rrd"):
                with warnings.catch_warnings():  # no footer: the download goes on
                    warnings.simplefilter("ignore")
                    try:
                        found = [r.application_id
                                 for r in rerun.chunk.RrdReader(rrd).recordings()]
                    except RuntimeError:  # too short to read yet
                        pass
    finally:
        download.kill()
        download.wait()
    return found


@pytest.mark.parametrize("args, message", [
    (["--live", "RUN"], "colcos-view: error: --live and the run directory RUN: give one or "
     "the other (--live watches a running deployment, a run directory or --bag shows a "
     "finished run)\n"),
    (["--live", "--bag", "B"], "colcos-view: error: --live and --bag B: give one or the "
     "other (--live watches a running deployment, a run directory or --bag shows a finished "
     "run)\n"),
    (["--live", "--rate", "0"], "colcos-view: error: argument --rate: '0': expected a rate "
     "> 0 (per second)\n"),
    (["--live", "--port", "70000"], "colcos-view: error: argument --port: '70000': expected "
     "a TCP port 1-65535\n"),
])
def test_usage_errors_exit_2(args: list[str], message: str,
                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        cli.view(args)
    assert done.value.code == 2
    assert capsys.readouterr().err.endswith(message)


def test_a_missing_world_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "world.yaml"
    assert cli.view(["--live", "--world", str(missing)]) == 2
    assert capsys.readouterr().err == (f"colcos-view: --world {missing}: no such file "
                                       "(expected a world YAML, e.g. RUN_DIR/world.yaml)\n")


def test_a_file_that_cannot_be_written_is_named(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "no-such-dir" / "live.rrd"
    assert cli.view(["--live", "--save", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"colcos-view: --save {out}: ") and "No such file" in err


def test_without_live_it_is_the_finished_runs_view(capsys: pytest.CaptureFixture[str]
                                                   ) -> None:
    with pytest.raises(SystemExit) as done:
        cli.view([])
    assert done.value.code == 2
    assert capsys.readouterr().err.endswith(
        "colcos-view: error: give a run directory or --bag BAG_DIR (one of them)\n")
