"""Rig mode of the arena: poses from a (fake) tracker, no physics, no simulated sensors."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import BIN, Processes
from diagnostic_msgs.msg import DiagnosticArray
from rosprobe import FakeTracker, ThreadedParticipant

from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.release import Refusal
from colcos_arena import placement, tracked
from paper_species import render
from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_runtime import qos

ROBOTS = ("robot_1", "robot_2")
RIG_TRIAL = {"mode": "rig", "timing": "realtime", "control_rate_hz": 10.0,
             "pose_timeout_s": 0.5, "status_period_s": 0.1, "response_timeout_s": 2.0}


def rig_world(tmp_path: Path, **trial: float) -> tuple[Path, world_config.WorldConfig]:
    data = {"robots": {"count": 2}, "goals": {"grid": [2, 1]},
            "trial": {**RIG_TRIAL, "t_out_s": 30.0, **trial}}
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path, world_config.load(path)


def start_arena(procs: Processes, path: Path, out: Path, *args: str):
    return procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(path),
                                 "--out", str(out), *args])


def wait_running(tracker: FakeTracker, arena) -> None:
    assert tracker.spin_until(lambda: tracker.status.get("state") == "running", 30.0), (
        arena.log_path.read_text())


def test_rig_mode_needs_realtime_timing():
    with pytest.raises(ConfigError, match="world.trial.timing = 'lockstep' with "
                                          "world.trial.mode = 'rig': expected 'realtime'"):
        world_config.load(None, {"trial.mode": "rig"})


def test_tracked_simulation_loses_and_finds_a_stale_robot():
    cfg = world_config.load(None, {"robots.count": 2, "trial.mode": "rig",
                                   "trial.timing": "realtime", "trial.pose_timeout_s": 0.5})
    rig = tracked.TrackedSimulation(cfg, [1], DEFAULT_SPEC)
    start = np.array([[[0.3, 0.2, 0.0], [0.8, 0.4, 1.0]]])
    rig.place(start)
    moved = start + [[[0.01, 0.0, 0.1], [0.02, 0.0, 0.0]]]
    rig.track(moved, np.array([[0.1, 0.6]]))  # robot_2's pose is 0.6 s old: lost
    assert rig.step == 1
    assert rig.poses.tolist() == [[moved[0, 0].tolist(), start[0, 1].tolist()]]
    assert rig.pose_lost.tolist() == [[False, True]]
    assert (rig.pose_lost_step.tolist(), rig.losses.tolist()) == ([[-1, 1]], [[0, 1]])
    assert rig.release(0, 1) is Refusal.POSE_LOST
    rig.track(moved, np.array([[0.1, 0.5]]))  # 0.5 s is within the timeout: tracked again
    assert rig.pose_lost.tolist() == [[False, False]]
    assert rig.poses.tolist() == moved.tolist()
    assert (rig.pose_lost_step.tolist(), rig.losses.tolist()) == ([[-1, -1]], [[0, 1]])
    assert rig.release(0, 1) is None  # released
    assert rig.release_xy[0, 1].tolist() == moved[0, 1, :2].tolist()


def test_rig_release_on_a_goal_shows_repellent_and_the_referee_succeeds(procs, tmp_path,
                                                                      ros_env):
    path, cfg = rig_world(tmp_path)
    goals = placement.goal_positions(cfg)
    out = tmp_path / "run"
    arena = start_arena(procs, path, out)
    tracker = FakeTracker(ROBOTS, int(ros_env["ROS_DOMAIN_ID"]))
    try:
        tracker.poses["robot_1"] = (0.30, 0.20, 0.0)
        tracker.commands["robot_1"] = (2.0, 2.0)
        on_goal_2 = (float(goals[1, 0]), float(goals[1, 1]), 1.0)
        tracker.poses["robot_2"] = on_goal_2
        wait_running(tracker, arena)
        # The arena publishes no readings and no poses in rig mode: only the tracker does.
        graph = tracker.node
        for robot in ROBOTS:
            for topic in (names.COLOUR_SENSORS, names.PROXIMITY):
                assert graph.get_publishers_info_by_topic(names.robot_topic(robot, topic)) == []
            pose_pubs = graph.get_publishers_info_by_topic(
                names.robot_topic(robot, names.TRACKED_POSE))
            assert [p.node_name for p in pose_pubs] == ["fake_tracker"]
            pose_subs = graph.get_subscriptions_info_by_topic(
                names.robot_topic(robot, names.TRACKED_POSE))
            assert [p.node_name for p in pose_subs] == [names.ARENA_NODE]
        # "running" goes out as the trial starts: give the arena a few of robot_1's commands
        # (20 Hz) before asking.
        tracker.spin_until(lambda: False, 0.5)
        moving = tracker.release("robot_1")
        assert (moving.success, moving.message) == (False, Refusal.MOVING.value)
        first = tracker.release("robot_2")
        assert (first.success, first.message) == (True, "released")
        # The screen shows robot_2's repellent at its tracked position, pixel for pixel.
        released = np.array([False, True])
        release_xy = np.array([[0.0, 0.0], on_goal_2[:2]])
        expected = render(goals, release_xy, released, cfg.attractive, cfg.repellent, cfg.arena)
        assert tracker.spin_until(lambda: tracker.image is not None and np.array_equal(
            codec.decode_rgb_image(tracker.image), expected), 10.0)
        assert expected[..., 0].max() > 0  # there is red on the screen
        # robot_1 drives onto goal 0 (the tracker says so), stops, and releases.
        tracker.poses["robot_1"] = (float(goals[0, 0]), float(goals[0, 1]), 0.5)
        tracker.commands["robot_1"] = (0.0, 0.0)
        tracker.spin_until(lambda: False, 0.5)  # a few ticks: the zero command is applied
        second = tracker.release("robot_1")
        assert (second.success, second.message) == (True, "released")
        assert tracker.spin_until(lambda: arena.poll() is not None, 10.0)
    finally:
        tracker.close()
    assert arena.returncode == 0, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    assert (record["success"], record["mode"], record["timing"]) == (True, "rig",
                                                                     "realtime")
    assert [r["state"] for r in record["robots"]] == ["released", "released"]
    assert [r["position"] for r in record["robots"]] == [goals[0].tolist(), goals[1].tolist()]
    assert [g["occupants"] for g in record["goals"]] == [["robot_1"], ["robot_2"]]
    assert record["tracking"]["lost"] == []
    assert [r["times_lost"] for r in record["tracking"]["robots"]] == [0, 0]
    assert (out / "trajectory.csv").exists()


def test_robot_whose_tracked_pose_stops_is_reported_lost(procs, tmp_path, ros_env):
    path, _ = rig_world(tmp_path, t_out_s=4.0)
    out = tmp_path / "run"
    arena = start_arena(procs, path, out)
    tracker = FakeTracker(ROBOTS, int(ros_env["ROS_DOMAIN_ID"]))
    try:
        tracker.poses["robot_1"] = (0.30, 0.20, 0.0)
        tracker.commands["robot_1"] = (2.0, 2.0)
        tracker.poses["robot_2"] = (0.80, 0.60, 0.0)
        wait_running(tracker, arena)
        # The start is announced at once (at sim time 0), not at the next status period.
        first = next(s for s in tracker.statuses if s["state"] == "running")
        assert first["sim_time_s"] == "0.000"
        assert (tracker.status["lost"], tracker.status_level) == ("", 0)
        tracker.poses["robot_2"] = None  # the tracker stops seeing robot_2
        stopped = time.monotonic()
        assert tracker.spin_until(lambda: tracker.status.get("lost") == "robot_2", 5.0)
        assert time.monotonic() - stopped >= 0.5  # not before trial.pose_timeout_s
        assert tracker.status_level == 1  # WARN
        refused = tracker.release("robot_2")
        assert (refused.success, refused.message) == (False, Refusal.POSE_LOST.value)
        tracker.poses["robot_2"] = (0.80, 0.60, 0.0)  # seen again ...
        assert tracker.spin_until(lambda: tracker.status.get("lost") == "", 5.0)
        tracker.poses["robot_2"] = None  # ... and lost again until the time-out
        assert tracker.spin_until(lambda: arena.poll() is not None, 15.0)
    finally:
        tracker.close()
    assert arena.returncode == 0, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    assert record["success"] is False
    assert record["reason"].startswith("time-out with robot_1, robot_2 not released")
    tracking = record["tracking"]
    assert (tracking["lost"], tracking["pose_timeout_s"]) == (["robot_2"], 0.5)
    lost = {r["name"]: r for r in tracking["robots"]}
    assert (lost["robot_1"]["lost"], lost["robot_1"]["times_lost"]) == (False, 0)
    assert (lost["robot_2"]["lost"], lost["robot_2"]["times_lost"]) == (True, 2)
    assert 0.5 < lost["robot_2"]["lost_since_s"] < record["sim_time_s"]
    log = arena.log_path.read_text()
    assert log.count("robot_2 lost: no tracked pose for 0.5 s") == 2
    assert log.count("robot_2 tracked again") == 1


def test_rig_start_waits_for_every_tracked_pose(procs, tmp_path, ros_env):
    path, _ = rig_world(tmp_path, startup_timeout_s=5.0)  # discovery: up to ~3 s
    arena = start_arena(procs, path, tmp_path / "run")
    tracker = FakeTracker(ROBOTS, int(ros_env["ROS_DOMAIN_ID"]))
    try:
        tracker.poses["robot_1"] = (0.30, 0.20, 0.0)  # robot_2 is never seen
        assert tracker.spin_until(lambda: arena.poll() is not None, 20.0)
    finally:
        tracker.close()
    assert arena.returncode == 1, arena.log_path.read_text()
    assert ("missing robots robot_2 (no wheel_cmd publisher or no tracked_pose yet)"
            in arena.log_path.read_text())
    record = json.loads((tmp_path / "run" / "result.json").read_text())
    assert (record["phase"], record["failure"], record["robots_present"]) == (
        "start-up", "start-up", ["robot_1"])


def test_rig_start_waits_for_a_named_status_listener(procs, tmp_path, ros_env):
    # A serial bridge passes readings only once it hears the trial run: the arena waits for it.
    path, _ = rig_world(tmp_path, startup_timeout_s=60.0)
    arena = start_arena(procs, path, tmp_path / "run", "--wait-for-status-listener",
                        "late_bridge")
    domain = int(ros_env["ROS_DOMAIN_ID"])
    tracker = FakeTracker(ROBOTS, domain)
    listener = None
    try:
        tracker.poses.update(robot_1=(0.30, 0.20, 0.0), robot_2=(1.10, 0.60, 0.0))
        # Every robot is there within a second or two; without its listener the trial waits.
        assert not tracker.spin_until(lambda: tracker.status.get("state") == "running", 6.0)
        assert tracker.statuses and {s["state"] for s in tracker.statuses} == {"waiting"}
        listener = ThreadedParticipant("late_bridge", domain)
        heard: list[str] = []
        listener.node.create_subscription(
            DiagnosticArray, names.ARENA_STATUS,
            lambda m: heard.append(codec.decode_trial(m)[0]), qos.STATUS_QOS)
        listener.start()
        wait_running(tracker, arena)
        assert tracker.spin_until(lambda: "running" in heard, 10.0)
    finally:
        tracker.close()
        if listener is not None:
            listener.close()
    log = arena.log_path.read_text()
    assert "all robots present; trial starts" in log
    assert "starting although" not in log


def test_rig_start_up_ends_when_a_named_status_listener_never_comes(procs, tmp_path, ros_env):
    path, _ = rig_world(tmp_path, startup_timeout_s=3.0)
    arena = start_arena(procs, path, tmp_path / "run", "--wait-for-status-listener",
                        "serial_bridge")
    tracker = FakeTracker(ROBOTS, int(ros_env["ROS_DOMAIN_ID"]))
    try:
        tracker.poses.update(robot_1=(0.30, 0.20, 0.0), robot_2=(1.10, 0.60, 0.0))
        assert tracker.spin_until(lambda: arena.poll() is not None, 30.0)
    finally:
        tracker.close()
    assert arena.returncode == 1, arena.log_path.read_text()
    message = ("start-up timeout after 3.0 s: --wait-for-status-listener nodes not listening "
               "to /arena/status: serial_bridge (not subscribed)")
    assert message in arena.log_path.read_text()
    record = json.loads((tmp_path / "run" / "result.json").read_text())
    assert (record["phase"], record["failure"], record["reason"], record["robots_present"]) == (
        "start-up", "start-up", message, ["robot_1", "robot_2"])
    assert {s["state"] for s in tracker.statuses} == {"waiting"}
