"""Faults the robot process survives: its arena going silent, and a hung callback."""

from __future__ import annotations

import json
import time

from support import BIN
from test_robot_node import STEP, good_reading, start_robot
from test_system_deployment import start_two_robots

from colcos_interfaces_py.spec import DEFAULT_SPEC


def test_robot_holds_still_when_readings_stop_and_resumes_when_they_return(procs, ros_env):
    robot, arena = start_robot(procs, ros_env, "hold_after_s:=0.5")
    try:
        colour, prox = good_reading()
        left, right = arena.send(1 * STEP, colour, prox)
        assert abs(DEFAULT_SPEC.wheel_radius_m * (left + right) / 2 - 0.04) < 1e-12
        # Silence: one zero command, stamped 1 ns after the last reading (it answers none).
        assert arena.spin_until(lambda: STEP + 1 in arena.commands, 5.0)
        assert arena.commands[STEP + 1] == (0.0, 0.0)
        arena.spin_until(lambda: False, 1.0)
        assert sorted(arena.commands) == [STEP, STEP + 1]  # held once, not repeatedly
        left, right = arena.send(2 * STEP, colour, prox)  # readings return: driving again
        assert abs(DEFAULT_SPEC.wheel_radius_m * (left + right) / 2 - 0.04) < 1e-12
    finally:
        arena.close()
    log = robot.log_path.read_text()
    assert log.count("holding still (zero command)") == 1
    assert "readings are back" in log


def test_bad_runtime_parameter_exits_2_naming_it(procs):
    robot = procs.start("robot", [str(BIN / "colcos-robot"), "--ros-args", "-r",
                                  "__ns:=/robot_1", "-p", "hold_after_s:=-1.0"])
    assert robot.wait(timeout=30) == 2
    assert "hold_after_s" in robot.log_path.read_text()


def test_hung_robot_is_reported_unresponsive_while_its_process_lives(procs, tmp_path):
    arena, robots, out = start_two_robots(procs, tmp_path, ("-p", "fault_stall_at_s:=3.0"))
    started = time.monotonic()
    assert arena.wait(timeout=120) == 0, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    lost = record["robots"][1]
    assert (lost["name"], lost["state"], lost["responsive"]) == ("robot_2", "unresponsive",
                                                                 False)
    assert lost["lost_time_s"] == 3.0  # lockstep: the step it stopped answering
    assert record["robots"][0]["responsive"] is True
    assert robots[1].poll() is None, "the hung robot's process must still be alive"
    assert "fault_stall_at_s reached; stalling" in robots[1].log_path.read_text()
    assert time.monotonic() - started < 120
