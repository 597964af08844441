"""The scene of a running deployment, built from its messages' values (no ROS)."""

from __future__ import annotations

import numpy as np
import pytest

from colcos_arena.sensors import sensor_points
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import ArenaConfig
from colcos_view import scene

GOALS = np.array([[0.2, 0.3], [0.6, 0.3], [0.4, 1.1]])


def live(repellent: bool = True) -> scene.LiveScene:
    return scene.LiveScene(ArenaConfig(), GOALS, repellent=repellent, trail_s=1.0)


def test_an_empty_scene_has_the_goals_free_and_no_robot() -> None:
    now = live().scene()
    assert (now.time_s, now.robots, now.image, now.released) == (0.0, (), None, 0)
    assert [g.occupant for g in now.goals] == [None, None, None]
    assert np.array_equal(np.array([g.position for g in now.goals]), GOALS)


def test_poses_make_the_robots_in_number_order_with_trails_of_the_last_trail_s() -> None:
    view = live()
    for k in range(6):  # t = 0, 0.4, ..., 2.0
        view.pose("robot_10", 0.4 * k, (0.1 * k, 0.5, 0.0))
        view.pose("robot_2", 0.4 * k, (0.5, 0.1 * k, 1.5))
    now = view.scene()
    assert [r.name for r in now.robots] == ["robot_2", "robot_10"]
    assert now.time_s == pytest.approx(2.0)
    two = now.robots[0]
    assert two.pose.tolist() == [0.5, pytest.approx(0.5), 1.5]
    # Kept: t >= 2.0 - 1.0 (1.2, 1.6, 2.0), oldest first.
    assert two.trail[:, 1] == pytest.approx([0.3, 0.4, 0.5])
    assert np.array_equal(two.sensors, sensor_points(two.pose, DEFAULT_SPEC))
    assert now.robot_radius_m == DEFAULT_SPEC.radius_m


def test_a_trail_keeps_one_pose_a_trail_step_and_ends_at_the_latest() -> None:
    view = scene.LiveScene(ArenaConfig(), GOALS, trail_s=1.0, trail_step_s=0.25)
    for k in range(11):  # t = 0, 0.1, ..., 1.0
        view.pose("robot_1", 0.1 * k, (0.1 * k, 0.5, 0.0))
    # Kept: from t = 0.0 (not older than 1.0 s), one a 0.25 s step (0, 0.3, 0.6, 0.9) with
    # the last of each step's poses in it, the latest (1.0) last.
    assert view.scene().robots[0].trail[:, 0] == pytest.approx([0.2, 0.5, 0.8, 1.0])
    assert view.trails["robot_1"][0][0] == 0.0


def test_states_come_from_the_status_and_the_wheel_commands() -> None:
    view = live()
    for i in range(1, 6):
        view.pose(f"robot_{i}", 1.0, (0.1 * i, 0.5, 0.0))
    view.command("robot_1", 0.0, 0.0)
    view.command("robot_2", 0.0, 0.0)
    view.command("robot_2", 1.0, -1.0)  # moving again
    view.set_status({"done_robots": "robot_3, robot_4", "assigned_goals": "robot_3:2",
                     "unresponsive_robots": "robot_5", "lost": ""})
    now = view.scene()
    assert [r.state for r in now.robots] == ["stopped", "moving", "released", "released",
                                             "unresponsive"]
    assert now.released == 2
    assert [g.occupant for g in now.goals] == [None, None, "robot_3"]


def test_in_the_ablation_done_robots_are_stopped_and_lost_robots_are_lost() -> None:
    view = live(repellent=False)
    view.pose("robot_1", 0.0, (0.1, 0.1, 0.0))
    view.pose("robot_2", 0.0, (0.2, 0.1, 0.0))
    view.set_status({"done_robots": "robot_1", "lost": "robot_2"})
    assert [r.state for r in view.scene().robots] == ["stopped", "lost"]


def test_an_assignment_to_an_unknown_goal_is_left_out() -> None:
    view = live()
    view.set_status({"assigned_goals": "robot_1:7, robot_2:x, robot_3:0"})
    assert [g.occupant for g in view.scene().goals] == ["robot_3", None, None]
    assert view.refused == 1  # robot_2:x; robot_1's goal 7 is not the world's


def test_every_state_has_a_colour() -> None:
    assert set(scene.STATE_RGB) == set(scene.STATES)
