"""colcos-view: what a run logs for Rerun, the recording file, and the server on loopback."""

from __future__ import annotations

import os
import signal
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr

from colcos_interfaces_py.screen import arena_to_screen
from colcos_view import rerun_finished, rerun_log, rerun_server, scene
from colcos_view.run_source import load_run, screen_key
from engine_runs import engine_run_dir
from sockets import free_port, listening
from support import BIN


def _rgba(rgb: tuple[int, int, int]) -> int:
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return engine_run_dir(tmp_path_factory.mktemp("run"), {
        "robots.count": 3, "arena.pixels_x": 286, "arena.pixels_y": 160}, 200.0, 8)


@pytest.fixture(scope="module")
def logged(run_dir: Path, tmp_path_factory: pytest.TempPathFactory
           ) -> tuple[list[tuple[str, Any]], Path]:
    """Every (entity, archetype) logged for the run, in order, and the .rrd written."""
    calls: list[tuple[str, Any]] = []
    original = rr.RecordingStream.log
    patch = pytest.MonkeyPatch()

    def spy(self: Any, entity: str, value: Any, *args: Any, **kwargs: Any) -> None:
        calls.append((entity, value))
        original(self, entity, value, *args, **kwargs)

    patch.setattr(rr.RecordingStream, "log", spy)
    try:
        rrd = tmp_path_factory.mktemp("rrd") / "run.rrd"
        assert rerun_log.log_run(load_run(run_dir), rrd) == len(load_run(run_dir).path.times)
    finally:
        patch.undo()
    return calls, rrd


def _values(batch: Any) -> list[Any]:
    return list(batch.as_arrow_array().to_pylist())


def test_the_last_row_shows_every_robot_where_the_run_left_it(
        run_dir: Path, logged: tuple[list[tuple[str, Any]], Path]) -> None:
    calls, _ = logged
    run = load_run(run_dir)
    robots = [v for e, v in calls if e == "/arena/robots"]
    assert len(robots) == len(run.path.times)
    np.testing.assert_allclose(np.array(_values(robots[-1].positions)),
                               arena_to_screen(run.path.poses[-1, :, :2], run.arena),
                               rtol=1e-6)
    final = scene.scene_at(run, len(run.path.times) - 1, image=False)
    assert _values(robots[-1].colors) == [_rgba(scene.STATE_RGB[r.state])
                                          for r in final.robots]
    names = [v for e, v in calls if e == "/arena/labels/robots"][-1]
    assert _values(names.labels) == ["robot_1", "robot_2", "robot_3"]
    radius = _values(robots[-1].radii)[0]  # one radius for every robot
    below = np.array(_values(robots[-1].positions)) + [0.0, rerun_log.ROBOT_LABEL_BELOW
                                                        * radius]
    np.testing.assert_allclose(np.array(_values(names.positions)), below, rtol=1e-6)
    goal_names = [v for e, v in calls if e == "/arena/labels/goals"][-1]
    assert _values(goal_names.labels) == [f"goal {k}" for k in range(len(final.goals))]
    goals = [v for e, v in calls if e == "/arena/goals"][-1]
    assert _values(goals.colors) == [_rgba(scene.HELD_GOAL_RGB if g.occupant
                                           else scene.FREE_GOAL_RGB) for g in final.goals]
    released = [v for e, v in calls if e == "/series/released"]
    assert _values(released[0].scalars) == [0.0]
    assert _values(released[-1].scalars) == [float(final.released)]


def test_the_screen_is_logged_once_per_change(
        run_dir: Path, logged: tuple[list[tuple[str, Any]], Path]) -> None:
    calls, _ = logged
    run = load_run(run_dir)
    keys = [screen_key(run, k) for k in range(len(run.path.times))]
    changes = 1 + sum(a != b for a, b in zip(keys, keys[1:]))
    assert sum(e == "/arena/screen" for e, _ in calls) == changes
    assert changes == 1 + int(run.path.released[-1].sum())  # one change per release


def test_the_log_names_every_state_change_in_order(
        run_dir: Path, logged: tuple[list[tuple[str, Any]], Path]) -> None:
    calls, _ = logged
    run = load_run(run_dir)
    states = [[scene.scene_at(run, k, image=False).robots[i].state
               for k in range(len(run.path.times))] for i in range(3)]
    texts = [_values(v.text)[0] for e, v in calls if e == "/log"]
    for i, trace in enumerate(states):
        changes = [s for k, s in enumerate(trace) if k == 0 or s != trace[k - 1]]
        assert [t.split(": ")[1] for t in texts if t.startswith(f"robot_{i + 1}: ")] == changes


def test_the_recording_file_verifies_and_holds_every_entity(
        logged: tuple[list[tuple[str, Any]], Path]) -> None:
    calls, rrd = logged
    done = subprocess.run([str(BIN / "rerun"), "rrd", "verify", str(rrd)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "1 file verified without error" in done.stdout + done.stderr
    assert {e for e, _ in calls if e.startswith("/")} == {  # the rest: the layout
        "/arena/screen", "/arena/robots", "/arena/headings", "/arena/sensors",
        "/arena/goals", "/arena/labels/robots", "/arena/labels/goals", "/series/released",
        "/log",
        "/arena/trails/robot_1", "/arena/trails/robot_2", "/arena/trails/robot_3"}


def test_viewer_url_and_serve_command_bind_the_given_host() -> None:
    assert rerun_server.viewer_url("127.0.0.1", 9090, 9876) == (
        "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy")
    assert rerun_server.viewer_url("::1", 80, 81) == (
        "http://[::1]:80/?url=rerun%2Bhttp%3A%2F%2F%5B%3A%3A1%5D%3A81%2Fproxy")
    binary = rerun_server.rerun_binary()
    assert binary is not None and binary.name == "rerun" and binary.parent.name == "rerun_cli"
    assert rerun_server.serve_command(Path("/r/run.rrd"), "127.0.0.1", 1, 2, binary) == [
        str(binary), "--serve-web", "/r/run.rrd", "--bind", "127.0.0.1", "--web-viewer-port",
        "1", "--port", "2"]


def test_save_writes_the_file_and_serves_nothing(run_dir: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.rrd"
    assert rerun_finished.main([str(run_dir), "--save", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n"
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    ([], "give a run directory or --bag BAG_DIR (one of them)"),
    (["RUN", "--robot", "2"], "--run and --robot go with --bag"),
    (["RUN", "--port", "0"], "argument --port: '0': expected a TCP port 1-65535"),
    (["RUN", "--grpc-port", "70000"],
     "argument --grpc-port: '70000': expected a TCP port 1-65535"),
    (["RUN", "--port", "http"], "argument --port: 'http': expected a TCP port 1-65535"),
])
def test_usage_errors_exit_2(args: list[str], message: str,
                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        rerun_finished.main(args)
    assert done.value.code == 2
    assert capsys.readouterr().err.endswith(f"colcos-view: error: {message}\n")


def test_a_directory_without_a_run_is_named(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert rerun_finished.main([str(tmp_path)]) == 2
    assert capsys.readouterr().err == (f"colcos-view: {tmp_path}: no result.json (not a run "
                                       "directory?)\n")


def test_the_server_listens_on_loopback_only_and_serves_the_viewer(run_dir: Path) -> None:
    web, grpc = free_port(), free_port()
    proc = subprocess.Popen([str(BIN / "colcos-view"), str(run_dir), "--port", str(web),
                             "--grpc-port", str(grpc)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # printed once the viewer's port answers
        assert line == f"open {rerun_server.viewer_url('127.0.0.1', web, grpc)}\n"
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:  # the gRPC port opens beside the web one
            found = listening(proc.pid)
            if len(found) >= 2:
                break
            time.sleep(0.2)
        assert found == sorted([("127.0.0.1", web), ("127.0.0.1", grpc)])
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as page:
            assert page.status == 200
            assert b"<html" in page.read().lower()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0
        assert listening(proc.pid) == []
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert _serving() == []  # the rerun server went with it


def _serving() -> list[str]:
    """Command lines of running rerun servers of colcos-view's recordings."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                argv = Path(f"/proc/{entry}/cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            if "--serve-web" in argv and "colcos-view-" in argv:
                out.append(argv.replace("\0", " "))
    return out
