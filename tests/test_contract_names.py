"""Robot names and robot topics: built and parsed back by one pair of functions each."""

from __future__ import annotations

import pytest

from colcos_interfaces_py import names


def test_a_robot_name_reads_back_its_index() -> None:
    assert [names.robot_name(i) for i in (1, 2, 10)] == ["robot_1", "robot_2", "robot_10"]
    assert [names.robot_index(names.robot_name(i)) for i in (1, 2, 10)] == [1, 2, 10]
    assert names.robot_index("/robot_3") == 3


@pytest.mark.parametrize("name", ["robot_0", "robot_03", "robot_x", "robot3", "robot_3/a", ""])
def test_what_is_no_robot_name_is_refused_by_value(name: str) -> None:
    with pytest.raises(ValueError) as refused:
        names.robot_index(name)
    assert str(refused.value) == (f"robot name {name!r} is not of the form robot_<n> with "
                                  "n >= 1")


def test_a_robot_topic_splits_back_into_robot_and_leaf() -> None:
    for leaf in (names.TRACKED_POSE, names.WHEEL_CMD, names.COLOUR_SENSORS, names.PROXIMITY):
        topic = names.robot_topic("robot_12", leaf)
        assert topic == f"/robot_12/{leaf}"
        assert names.split_robot_topic(topic) == ("robot_12", leaf)


@pytest.mark.parametrize("topic", [names.ARENA_STATUS, names.CLOCK, "/robot_0/wheel_cmd",
                                   "/robot_03/wheel_cmd", "/robot_3/a/b", "/robot_3/",
                                   "robot_3/wheel_cmd", "/robot_3"])
def test_a_name_of_no_robot_topic_splits_into_none(topic: str) -> None:
    assert names.split_robot_topic(topic) is None


@pytest.mark.parametrize("name, expected", [("robot_1", True), ("robot_12", True),
                                            ("robot_0", False), ("/robot_1", False),
                                            ("robot_01", False), ("robot_", False),
                                            ("robot_1\n", False), ("arena", False)])
def test_a_robot_name_is_robot_and_its_number(name: str, expected: bool) -> None:
    assert names.is_robot(name) is expected
