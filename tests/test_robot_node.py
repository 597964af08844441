"""The robot process against a stand-in arena: one command per reading, bad input, release."""

from __future__ import annotations

import subprocess

import numpy as np
from support import BIN, Processes
from rosprobe import FakeArena

from colcos_interfaces_py import codec
from colcos_interfaces_py.spec import DEFAULT_SPEC

STEP = 200_000_000


def good_reading(level: float = 0.0) -> tuple:
    counts = np.zeros((4, 4), dtype=np.uint16)
    counts[:, 2] = round(level * DEFAULT_SPEC.counts_per_level)
    return (codec.encode_colour_sensors(counts, 0, "robot_1"),
            codec.encode_proximity(np.full(3, np.inf), 0, "robot_1", DEFAULT_SPEC))


def start_robot(procs: Processes, ros_env: dict[str, str], *params: str
                ) -> tuple[subprocess.Popen, FakeArena]:
    """robot_1's process (ROS parameters ``params``, e.g. "seed:=5") and a stand-in arena
    it has subscribed to."""
    args = [a for param in params for a in ("-p", param)]
    robot = procs.start("robot", [str(BIN / "colcos-robot"), "--ros-args", "-r",
                                  "__ns:=/robot_1", *args])
    arena = FakeArena("robot_1", int(ros_env["ROS_DOMAIN_ID"]))
    try:
        arena.wait_for_robot()
    except AssertionError:
        arena.close()
        raise
    return robot, arena


def test_robot_answers_bad_readings_with_zero_and_recovers(procs, ros_env):
    robot, arena = start_robot(procs, ros_env, "seed:=5")
    try:
        colour, prox = good_reading()
        left, right = arena.send(1 * STEP, colour, prox)
        v = DEFAULT_SPEC.wheel_radius_m * (left + right) / 2
        assert abs(v - 0.04) < 1e-12  # wandering at v_b = 4 cm/s
        bad_encoding, _ = good_reading()
        bad_encoding.encoding = "rgb8"
        assert arena.send(2 * STEP, bad_encoding, prox) == (0.0, 0.0)
        short, _ = good_reading()
        short.width = 3
        assert arena.send(3 * STEP, short, prox) == (0.0, 0.0)
        _, nan_prox = good_reading()
        nan_prox.ranges[1] = float("nan")
        assert arena.send(4 * STEP, colour, nan_prox) == (0.0, 0.0)
        left, right = arena.send(5 * STEP, colour, prox)
        assert abs(DEFAULT_SPEC.wheel_radius_m * (left + right) / 2 - 0.04) < 1e-12
        # Exactly one command per reading, each with its reading's stamp.
        assert sorted(arena.commands) == [k * STEP for k in range(1, 6)]
    finally:
        arena.close()
    log = robot.log_path.read_text()
    assert log.count("encoding 'rgb8', expected 'rgba16'") == 1
    assert "size 1x3, expected 1x4" in log
    assert "ranges [inf, nan, inf] must be >= 0 or +inf" in log
    assert "readings good again" in log


def test_robot_on_a_goal_stops_then_releases_once(procs, ros_env):
    procs.start("robot", [str(BIN / "colcos-robot"), "--ros-args", "-r", "__ns:=/robot_1"])
    arena = FakeArena("robot_1", int(ros_env["ROS_DOMAIN_ID"]))
    try:
        arena.wait_for_robot()
        colour, prox = good_reading(level=250.0)  # above the stop threshold 235
        assert arena.send(1 * STEP, colour, prox) == (0.0, 0.0)
        assert arena.releases == 0  # stop first; release at the next reading
        assert arena.send(2 * STEP, colour, prox) == (0.0, 0.0)
        assert arena.releases == 1
        for k in range(3, 6):
            assert arena.send(k * STEP, colour, prox) == (0.0, 0.0)
        assert arena.releases == 1
    finally:
        arena.close()


def test_robot_answers_again_after_a_far_future_stamp_and_a_new_trial(procs, ros_env):
    """Regression: one reading stamped far ahead made the robot ignore all later ones."""
    robot, arena = start_robot(procs, ros_env, "seed:=5")
    try:
        colour, prox = good_reading()
        stamps = [STEP, 10**18, 2 * STEP, 3 * STEP, 0, STEP]  # ..., then a new trial from 0
        for stamp in stamps[:4]:
            arena.send(stamp, colour, prox)
        arena.commands.clear()  # the new trial's stamps repeat the old ones'
        for stamp in stamps[4:]:
            arena.send(stamp, colour, prox)
        assert sorted(arena.commands) == [0, STEP]
    finally:
        arena.close()
    log = robot.log_path.read_text()
    assert "reading stamps went back to 400000000 ns; following the new stamps (1 times" in log
    assert log.count("reading stamps went back to") in (1, 2)  # at most every 5 s
