"""commands.dispatch: the command a command line names, its arguments, the default."""

from __future__ import annotations

import subprocess
import sys

import pytest

from colcos_runtime.commands import Command, dispatch, own_args

ROS = ["--ros-args", "-p", "image_topic:=/cam", "-r", "__node:=x"]


def _recording(calls: list[tuple[str, list[str], list[str]]], name: str,
               code: int) -> Command:
    def command(argv: list[str], own: list[str]) -> int:
        calls.append((name, argv, own))
        return code
    return command


def _run(argv: list[str], *, flags: bool = False) -> list[tuple[str, list[str], list[str]]]:
    calls: list[tuple[str, list[str], list[str]]] = []
    commands = {"calibrate": _recording(calls, "calibrate", 3),
                "snapshot": _recording(calls, "snapshot", 4)}
    code = dispatch(argv, commands, _recording(calls, "default", 5),
                    flags={"--live": _recording(calls, "live", 6)} if flags else None)
    assert code == {"calibrate": 3, "snapshot": 4, "default": 5, "live": 6}[calls[0][0]]
    return calls


def test_own_args_are_the_arguments_without_the_program_and_the_ros_ones():
    assert own_args(["prog", "a", *ROS, "--", "b"]) == ["a", "b"]
    assert own_args(["prog", *ROS]) == []
    assert own_args(["prog"]) == []


def test_the_first_own_argument_names_the_command_which_gets_the_rest_and_the_whole_line():
    line = ["colcos-tracker", "snapshot", "f.png", *ROS]
    assert _run(line) == [("snapshot", line, ["f.png"])]
    line = ["colcos-tracker", *ROS, "--", "calibrate", "f.png", "-o", "c.yaml"]
    assert _run(line) == [("calibrate", line, ["f.png", "-o", "c.yaml"])]


def test_a_command_word_after_the_first_argument_is_the_defaults_argument():
    line = ["colcos-tracker", "--config", "snapshot"]
    assert _run(line) == [("default", line, ["--config", "snapshot"])]
    assert _run(["colcos-tracker"]) == [("default", ["colcos-tracker"], [])]


def test_a_ros_argument_is_never_a_command():
    line = ["colcos-tracker", "--ros-args", "-r", "snapshot:=calibrate"]
    assert _run(line) == [("default", line, [])]


def test_a_flag_names_its_command_anywhere_and_is_taken_out_of_its_arguments():
    line = ["colcos-view", "--world", "w.yaml", "--live", "--sensors", *ROS]
    assert _run(line, flags=True) == [("live", line, ["--world", "w.yaml", "--sensors"])]
    line = ["colcos-view", "snapshot", "--live"]
    assert _run(line, flags=True) == [("live", line, ["snapshot"])]
    line = ["colcos-view", "run_dir"]
    assert _run(line, flags=True) == [("default", line, ["run_dir"])]


def test_malformed_ros_arguments_are_refused_with_rcls_reason():
    with pytest.raises(RuntimeError, match="Couldn't parse trailing -p flag"):
        dispatch(["prog", "--ros-args", "-p"], {}, _recording([], "default", 0))


def test_importing_the_module_loads_no_rclpy():
    code = "import sys, colcos_runtime.commands; print('rclpy' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout == "False\n"
