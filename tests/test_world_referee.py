"""The referee: goal assignment, occupancy, the success test and the verdict's reasons."""

from __future__ import annotations

import numpy as np
import pytest

from colcos_interfaces_py.world import load
from colcos_arena.referee import Verdict, assign_goals, deployed, occupancy, verdict
from colcos_arena.trial import Simulation
from colcos_arena.placement import goal_positions
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.release import Refusal, message

T, F = True, False
GOALS = np.array([[[0.5, 0.5], [0.75, 0.5], [0.5, 0.25]]])


def wire(refusal: Refusal | None) -> tuple[bool, str]:
    """The release service's answer as the Trigger response carries it."""
    return refusal is None, message(refusal)


def test_assign_goals_within_tolerance() -> None:
    xy = np.array([[[0.5, 0.5],  # on goal 0
                    [0.75, 0.625],  # exactly 0.125 from goal 1
                    [0.5, 0.375],  # 0.125 from goals 0 and 2: the first nearest wins
                    [0.9, 0.9],  # far from every goal
                    [0.5, 0.26]]])  # near goal 2 but not done
    done = np.array([[T, T, T, T, F]])
    got = assign_goals(xy, done, GOALS, 0.125)
    assert got.tolist() == [[0, 1, 0, -1, -1]]
    # A tighter tolerance drops the robots 0.125 away.
    assert assign_goals(xy, done, GOALS, 0.12).tolist() == [[0, -1, -1, -1, -1]]


def test_assign_goals_picks_the_nearest() -> None:
    xy = np.array([[[0.6, 0.5], [0.64, 0.5], [0.5, 0.4], [0.52, 0.36]]])
    got = assign_goals(xy, np.ones((1, 4), dtype=bool), GOALS, 0.2)
    assert got.tolist() == [[0, 1, 0, 2]]


def test_assign_goals_batch() -> None:
    goals = np.concatenate([GOALS, GOALS + 0.1])
    xy = np.array([[[0.5, 0.5], [0.85, 0.6]], [[0.5, 0.5], [0.85, 0.6]]])
    done = np.array([[T, T], [T, F]])
    assert assign_goals(xy, done, goals, 0.11).tolist() == [[0, -1], [-1, -1]]
    assert assign_goals(xy, done, goals, 0.15).tolist() == [[0, 1], [0, -1]]  # sqrt(0.02) away


def test_occupancy_counts_done_robots_per_goal() -> None:
    assigned = np.array([[0, 0, -1, 2], [1, 2, 0, -1], [-1, -1, -1, -1]])
    assert occupancy(assigned, 3).tolist() == [[2, 0, 1], [1, 1, 1], [0, 0, 0]]


def test_deployed_needs_exactly_one_per_goal() -> None:
    assigned = np.array([[0, 1, 2, -1], [0, 0, 2, 1], [0, 1, -1, -1], [2, 1, 0, -1]])
    assert deployed(assigned, 3).tolist() == [True, False, False, True]


def test_verdict_success() -> None:
    got = verdict(np.array([1, 0]), np.array([T, T]), np.array([T, T]), 2, False, "released")
    assert got == Verdict(True, "every goal holds exactly one released robot", ((1,), (0,)))


def test_verdict_success_with_a_spare_robot() -> None:
    got = verdict(np.array([0, -1, 1]), np.array([T, F, T]), np.array([T, T, T]), 2, False,
                  "stopped")
    assert got == Verdict(True, "every goal holds exactly one stopped robot", ((0,), (2,)))


def test_verdict_goal_with_two_robots() -> None:
    got = verdict(np.array([0, 0, -1]), np.array([T, T, F]), np.array([T, T, T]), 2, False,
                  "released")
    assert not got.success
    assert got.reason == "goal 0 holds 2 robots (robot_1, robot_2); no robot on goal 1"
    assert got.failure == "crowded"
    assert got.occupants == ((0, 1), ())


def test_verdict_empty_goal() -> None:
    got = verdict(np.array([0, -1]), np.array([T, F]), np.array([T, T]), 2, False, "released")
    assert got == Verdict(False, "no robot on goal 1", ((0,), ()), "empty")
    got = verdict(np.array([-1, -1, 1]), np.array([F, F, T]), np.array([T, T, T]), 3, False,
                  "released")
    assert got.reason == "no robot on goal 0, 2"


def test_verdict_time_out_with_robots_not_done() -> None:
    got = verdict(np.array([0, -1, -1]), np.array([T, F, F]), np.array([T, T, T]), 2, True,
                  "released")
    assert got.reason == "time-out with robot_2, robot_3 not released; no robot on goal 1"
    assert got.failure == "time-out"
    got = verdict(np.array([-1, -1]), np.array([F, F]), np.array([T, T]), 2, True, "stopped")
    assert got.reason == "time-out with robot_1, robot_2 not stopped; no robot on goal 0, 1"


def test_verdict_unresponsive_robot() -> None:
    got = verdict(np.array([0, -1]), np.array([T, F]), np.array([T, F]), 2, False, "released")
    assert got.reason == "unresponsive: robot_2; no robot on goal 1"
    assert got.failure == "unresponsive"
    # At the time-out, an unresponsive robot is not listed as pending.
    got = verdict(np.array([0, -1]), np.array([T, F]), np.array([T, F]), 2, True, "released")
    assert got.reason == "time-out; unresponsive: robot_2; no robot on goal 1"


def test_verdict_done_robot_off_every_goal() -> None:
    got = verdict(np.array([0, -1]), np.array([T, T]), np.array([T, T]), 2, False, "released")
    assert got.reason == "no robot on goal 1; released off every goal: robot_2"


def test_verdict_everything_at_once() -> None:
    got = verdict(np.array([1, 1, 1, -1, -1, -1]), np.array([T, T, T, T, F, F]),
                  np.array([T, T, T, T, F, T]), 3, True, "released")
    assert got.reason == ("time-out with robot_6 not released; unresponsive: robot_5; "
                          "goal 1 holds 3 robots (robot_1, robot_2, robot_3); "
                          "no robot on goal 0, 2; released off every goal: robot_4")
    assert got.occupants == ((), (0, 1, 2), ())


def _two_robot_sim() -> Simulation:
    cfg = load(None, {"robots.count": 2, "trial.t_out_s": 1.0,
                      "robots.poses": [[0.2, 0.2, 0.0], [1.2, 0.6, 1.0]]})
    sim = Simulation(cfg, [7], DEFAULT_SPEC)
    np.testing.assert_allclose(sim.goals[0], [[0.605, 0.4], [0.825, 0.4]], atol=1e-15)
    np.testing.assert_array_equal(sim.goals[0], goal_positions(cfg))
    return sim


def test_simulation_judges_success_on_hand_made_state() -> None:
    sim = _two_robot_sim()
    sim.poses[0, :, :2] = sim.goals[0][::-1] + [[0.05, 0.0], [0.0, -0.1]]
    sim.apply(np.zeros((1, 2, 2)))
    assert wire(sim.release(0, 0)) == (True, "released")
    assert wire(sim.release(0, 0)) == (False, "already released")
    sim.judge()
    assert not sim.finished[0]  # robot_2 has not released yet
    assert wire(sim.release(0, 1)) == (True, "released")
    sim.judge()
    assert sim.finished[0] and sim.success[0] and sim.finish_step[0] == 0
    assert sim.assigned().tolist() == [[1, 0]]
    assert sim.verdict(0) == Verdict(True, "every goal holds exactly one released robot",
                                     ((1,), (0,)))
    assert wire(sim.release(0, 1)) == (False, "trial already finished")


def test_simulation_time_out_verdict() -> None:
    sim = _two_robot_sim()
    sim.poses[0, 0, :2] = sim.goals[0, 0]
    wheels = np.zeros((1, 2, 2))
    wheels[0, 1] = 1.0
    for _ in range(5):  # 5 Hz: t_out 1 s is step 5
        sim.apply(wheels)
        assert wire(sim.release(0, 1)) == (False, "moving: the last applied command was not zero")
        sim.judge()
        assert not sim.finished[0]
        sim.advance()
    assert wire(sim.release(0, 0)) == (True, "released")
    sim.apply(wheels)
    sim.judge()
    assert sim.finished[0] and not sim.success[0] and sim.finish_step[0] == 5
    assert sim.verdict(0).reason == "time-out with robot_2 not released; no robot on goal 1"


def test_simulation_unresponsive_robot_verdict() -> None:
    sim = _two_robot_sim()
    sim.poses[0, 0, :2] = sim.goals[0, 1]
    sim.apply(np.zeros((1, 2, 2)))
    assert wire(sim.release(0, 0)) == (True, "released")
    sim.mark_unresponsive(0, 1)
    assert wire(sim.release(0, 1)) == (False, "marked unresponsive")
    assert wire(sim.release(0, 5)) == (False, "unknown robot")
    sim.judge()
    assert sim.finished[0] and not sim.success[0]  # everyone settled, goal 0 empty
    assert sim.verdict(0).reason == "unresponsive: robot_2; no robot on goal 0"


def test_simulation_release_refused_when_repellent_disabled() -> None:
    cfg = load(None, {"robots.count": 2, "repellent.enabled": False})
    sim = Simulation(cfg, [3], DEFAULT_SPEC)
    assert wire(sim.release(0, 0)) == (False, "repellent disabled in this world")
    with pytest.raises(ValueError, match=r"wheel commands \(2, 2\), expected \(1, 2, 2\)"):
        sim.apply(np.zeros((2, 2)))
