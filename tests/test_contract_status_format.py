"""The formats of /arena/status's lists: what the arena writes reads back equal, and an
entry not of its format is refused as written."""

from __future__ import annotations

import pytest

from colcos_interfaces_py.status_format import (
    Parsed,
    format_goal_assignments,
    format_robots,
    parse_goal_assignments,
    parse_robots,
)


def test_a_robot_list_reads_back_equal() -> None:
    text = format_robots(["robot_3", "robot_10", "robot_1"])
    assert text == "robot_3, robot_10, robot_1"
    assert parse_robots(text) == Parsed(("robot_3", "robot_10", "robot_1"))
    assert format_robots([]) == ""
    assert parse_robots("") == Parsed(())


def test_goal_assignments_read_back_equal() -> None:
    text = format_goal_assignments([("robot_2", 0), ("robot_1", 11)])
    assert text == "robot_2:0, robot_1:11"
    assert parse_goal_assignments(text) == Parsed((("robot_2", 0), ("robot_1", 11)))
    assert format_goal_assignments([]) == ""
    assert parse_goal_assignments("") == Parsed(())


def test_a_robot_list_refuses_what_is_no_robot_name() -> None:
    assert parse_robots(" robot_1,robot_x , robot_0,, /robot_2, robot_02,robot_4 ") == Parsed(
        ("robot_1", "robot_4"), ("robot_x", "robot_0", "/robot_2", "robot_02"))


def test_goal_assignments_refuse_what_is_not_robot_colon_goal() -> None:
    text = ("robot_1:7, robot_2:x, robot_3:0, robot_4, robot_5:-1, :2, robot_6: 1, x:1, "
            "robot_7:1:2")
    assert parse_goal_assignments(text) == Parsed(
        (("robot_1", 7), ("robot_3", 0)),
        ("robot_2:x", "robot_4", "robot_5:-1", ":2", "robot_6: 1", "x:1", "robot_7:1:2"))


@pytest.mark.parametrize("robots, message", [
    (["robot_1", "robot_x"], "robot name 'robot_x' is not of the form robot_<n> with n >= 1"),
    (["/robot_1"], "robot name '/robot_1' is not of the form robot_<n> with n >= 1"),
])
def test_a_robot_list_is_not_written_with_a_bad_name(robots: list[str], message: str) -> None:
    with pytest.raises(ValueError) as refused:
        format_robots(robots)
    assert str(refused.value) == message


@pytest.mark.parametrize("assigned, message", [
    ([("robot_1", -1)], "goal -1 of 'robot_1' must be an index >= 0"),
    ([("robot_1", True)], "goal True of 'robot_1' must be an index >= 0"),
    ([("robot_1", 1.0)], "goal 1.0 of 'robot_1' must be an index >= 0"),
    ([("robot_1", 0), ("robot 2", 1)],
     "robot name 'robot 2' is not of the form robot_<n> with n >= 1"),
])
def test_goal_assignments_are_not_written_with_a_bad_entry(assigned: list[tuple[str, int]],
                                                            message: str) -> None:
    with pytest.raises(ValueError) as refused:
        format_goal_assignments(assigned)
    assert str(refused.value) == message
