"""The twin's loop without ROS: a tick's bytes in and out, the trial's start, the display's
frame, exposures, a busy camera's stalls and the true paths, at exact times."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from colcos_interfaces_py import names, world
from colcos_rig import bridge, frames
from colcos_rig.rig_config import load_rig_config
from colcos_twin.camera import CAMERA_STALL_S
from colcos_twin.config import read_twin_config
from colcos_twin.loop import Exposure, Stall, TwinLoop, TwinSetup

IDS = {"robot_1": 1, "robot_2": 2}


class Clock:
    """A clock the test sets: the time the loop reads when it makes a robot's telemetry."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def make(tmp_path: Path) -> tuple[TwinLoop, Clock]:
    cfg = world.load(None, {"robots.count": 2, "goals.grid": [2, 1]})
    rig = load_rig_config({"arena": dataclasses.asdict(cfg.arena),
                           "robots": {"robot_1": 10, "robot_2": 11}})
    small = ["camera.image_width_px=640", "camera.image_height_px=360",
             "camera.focal_px=550"]
    setup = TwinSetup(rig, cfg, read_twin_config(None, small), IDS, tmp_path / "radio",
                      tmp_path / "twin.json")
    clock = Clock()
    return TwinLoop(setup, clock), clock


def test_the_first_running_status_dates_the_trial_start_and_later_ones_do_not(tmp_path):
    twin, _ = make(tmp_path)
    assert twin.fault_time(3.0) == -1.0
    assert twin.status(names.STATE_WAITING, 0.0, 1.0) is False
    assert twin.status(names.STATE_RUNNING, 2.5, 10.0) is True
    assert (twin.trial_start, twin.start_heard_s) == (7.5, 2.5)
    assert twin.status(names.STATE_RUNNING, 9.0, 11.0) is False
    assert twin.trial_start == 7.5 and twin.fault_time(9.0) == 1.5


def test_a_surface_of_another_shape_is_ignored_with_the_reason(tmp_path):
    twin, _ = make(tmp_path)
    shape = twin.surface.shape
    assert twin.show(np.zeros((2, 3, 3), np.uint8)) == (
        f"ignoring a display surface of (2, 3, 3): the rig's screen is {shape}")
    shown = np.full(shape, 7, np.uint8)
    assert twin.show(shown) is None
    assert twin.surface is shown and twin.surfaces == 1


def test_a_tick_answers_the_bridges_request_with_the_clocks_times_and_takes_commands(
        tmp_path):
    twin, clock = make(tmp_path)
    pc = bridge.Bridge(bridge.load_config({"robots": IDS}))
    clock.t = 0.125
    out = twin.tick(0.1, frames.request_telemetry(2, 0, 1))
    (reading,) = pc.receive(out)
    assert (reading.robot, reading.telemetry.system_time) == ("robot_2", 125)
    assert twin.asked == {"robot_2": 0.125}
    assert twin.tick(0.2, b"") == b""
    assert twin.tick(0.3, pc.command("robot_2", 1.0, 1.0, 1)) == b""
    assert twin.measure.telemetry_to_command_s == [0.3 - 0.125] and twin.asked == {}
    assert twin.commands == {"robot_1": 0, "robot_2": 1}
    assert twin.radio.wheels("robot_2") == (1.0, 1.0)
    before = twin.bodies.poses.copy()
    twin.tick(0.35, b"")
    moved = twin.bodies.poses - before
    assert np.all(moved[0] == 0.0) and np.any(moved[1] != 0.0)


def test_an_exposure_shows_the_robots_that_asked_for_telemetry(tmp_path):
    twin, _ = make(tmp_path)
    assert twin.expose(11, 0.5).on == []
    twin.tick(0.6, frames.request_telemetry(1, 0, 1))
    twin.status(names.STATE_RUNNING, 0.0, 0.6)
    exposure = twin.expose(12, 0.7)
    assert (exposure.stamp, exposure.at_s, exposure.on) == (12, 0.7, [0])
    assert exposure.fault_s == pytest.approx(0.1, abs=1e-12)
    assert np.array_equal(exposure.poses, twin.bodies.poses)


def test_a_busy_camera_skips_frames_and_counts_each_stalled_exposure_once(tmp_path):
    twin, _ = make(tmp_path)
    assert CAMERA_STALL_S == 2.0
    waiting = twin.expose(5, 1.0)
    assert twin.busy(None, False, 9.0) is Stall.NONE
    assert twin.busy(waiting, False, 2.9) is Stall.NONE
    assert twin.busy(waiting, False, 3.0) is Stall.STUCK
    assert twin.busy(waiting, False, 3.1) is Stall.NONE
    assert twin.busy(waiting, True, 3.2) is Stall.LATE
    assert (twin.frames_skipped, twin.camera_stalls) == (5, 1)
    later = twin.expose(6, 4.0)
    assert twin.busy(later, True, 6.0) is Stall.LATE
    assert (twin.frames_skipped, twin.camera_stalls) == (6, 2)


def test_published_frames_keep_the_true_paths_every_fifth_of_a_trial_second(tmp_path):
    twin, _ = make(tmp_path)
    poses = twin.bodies.poses
    twin.published(Exposure(1, 0.5, poses, [], -1.0), 0.6)  # before the trial: not kept
    twin.status(names.STATE_RUNNING, 0.0, 1.0)
    for k, at in enumerate((1.0, 1.1, 1.2, 1.35, 1.4, 1.6)):
        twin.published(Exposure(10 + k, at, poses, [], at - 1.0), at + 0.05)
    assert [round(t, 9) for t, _ in twin.truth_path] == [0.0, 0.2, 0.4, 0.6]
    assert twin.measure.frames_rendered == 7
    assert twin.measure.render_s == pytest.approx([0.1] + [0.05] * 6)
    twin.write_report(tmp_path / "twin.json", 2.0, 3)
    report = json.loads((tmp_path / "twin.json").read_text())
    assert list(report)[-9:] == ["radio", "pty_write_failures", "display_surfaces",
                                 "camera_frames_skipped", "camera_stalls", "camera_rate_hz",
                                 "trial_started_s", "start_heard_s", "ran_s"]
    assert (report["pty_write_failures"], report["trial_started_s"], report["ran_s"]) == (
        3, 1.0, 2.0)
    rows = list(csv.reader((tmp_path / "truth.csv").open()))
    assert rows[0] == ["time_s", "robot", "x_m", "y_m", "heading_rad"]
    assert [r[:2] for r in rows[1:3]] == [["0.000", "robot_1"], ["0.000", "robot_2"]]
    assert rows[1][2:] == [repr(float(v)) for v in poses[0]] and len(rows) == 9
