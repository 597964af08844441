"""The arena's status, progress line and rig-mode bookkeeping without ROS."""

from __future__ import annotations

import math

import numpy as np

from colcos_arena import result
from colcos_arena.node import rig, status
from colcos_arena.node.single import SingleTrial, TrialState
from colcos_arena.tracked import TrackedSimulation
from colcos_arena.trial import Simulation
from colcos_interfaces_py import world
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.release import Refusal, message

ROBOTS = ["robot_1", "robot_2"]
WORLD = {"robots.count": 2, "goals.grid": [2, 1]}


def wire(refusal: Refusal | None) -> tuple[bool, str]:
    """The release service's answer as the Trigger response carries it."""
    return refusal is None, message(refusal)


def simulation(**overrides: object) -> Simulation:
    config = world.load(None, {**WORLD, **overrides})
    return Simulation(config, [config.trial.seed], DEFAULT_SPEC)


def now(sim: Simulation) -> TrialState:
    """Trial 0 of ``sim`` as the status reads it."""
    return TrialState.of(sim)


def tracked() -> TrackedSimulation:
    config = world.load(None, {**WORLD, "trial.mode": "rig", "trial.timing": "realtime",
                               "trial.pose_timeout_s": 1.0})
    return TrackedSimulation(config, [config.trial.seed], DEFAULT_SPEC)


def test_periodic_is_due_first_then_once_a_period_or_when_forced() -> None:
    every = status.Periodic(1.0)
    assert [every.due(t) for t in (0.0, 0.2, 0.8)] == [True, False, False]
    assert every.due(1.0 - 1e-10) is True  # within 1e-9 s of the next time
    assert every.next_s == (1.0 - 1e-10) + 1.0
    assert every.due(1.2) is False
    assert every.due(1.2, force=True) is True
    assert every.next_s == 2.2


def test_real_time_factor() -> None:
    assert status.real_time_factor(10.0, 4.0) == 2.5
    assert status.real_time_factor(10.0, 0.0) == 0.0  # before the start


def test_status_values_of_a_waiting_trial() -> None:
    sim = simulation()
    assert status.values(now(sim), running=False, real_time_factor=0.0, late_commands=0,
                         rejected=0) == {
        "state": "waiting", "sim_time_s": "0.000", "step": "0", "robots_done": "0/2",
        "goals_occupied": "0/2", "unresponsive": "0", "real_time_factor": "0.00",
        "late_commands": "0", "rejected_messages": "0", "done_robots": "",
        "assigned_goals": "", "unresponsive_robots": ""}
    assert status.warns(now(sim)) is False


def test_status_values_of_a_running_trial_with_a_lost_robot_and_rig_keys() -> None:
    sim = simulation()
    sim.advance()
    sim.mark_unresponsive(0, 1)
    values = status.values(now(sim), running=True, real_time_factor=12.345, late_commands=3,
                           rejected=7, lost=["robot_1"])
    assert values == {
        "state": "running", "sim_time_s": "0.200", "step": "1", "robots_done": "0/2",
        "goals_occupied": "0/2", "unresponsive": "1", "real_time_factor": "12.35",
        "late_commands": "3", "rejected_messages": "7", "done_robots": "",
        "assigned_goals": "", "unresponsive_robots": "robot_2", "lost": "robot_1"}
    assert status.warns(now(sim)) is True
    assert status.values(now(sim), running=True, real_time_factor=0.0, late_commands=0,
                         rejected=0, lost=[])["lost"] == ""


def test_status_names_the_done_robots_and_the_goal_each_holds() -> None:
    sim = simulation(**{"robots.count": 3})
    sim.poses[0, 2, :2] = sim.goals[0, 1]  # robot_3 on goal 1; robot_1 on no goal
    sim.poses[0, 0, :2] = sim.goals[0].mean(axis=0) + [0.0, 0.3]
    assert wire(sim.release(0, 2)) == (True, "released")
    assert wire(sim.release(0, 0)) == (True, "released")
    values = status.values(now(sim), running=True, real_time_factor=1.0, late_commands=0,
                           rejected=0)
    assert (values["robots_done"], values["goals_occupied"], values["done_robots"],
            values["assigned_goals"], values["unresponsive_robots"]) == (
        "2/3", "1/2", "robot_1, robot_3", "robot_3:1", "")


def test_a_lost_tracked_pose_alone_warns() -> None:
    assert status.warns(now(simulation()), ["robot_2"]) is True


def test_status_values_of_a_finished_trial() -> None:
    sim = simulation()
    sim.mark_unresponsive(0, 0)
    sim.mark_unresponsive(0, 1)
    sim.judge()
    values = status.values(now(sim), running=True, real_time_factor=1.0, late_commands=0,
                           rejected=0)
    assert (values["state"], values["success"], values["reason"]) == (
        "finished", "false", "unresponsive: robot_1, robot_2; no robot on goal 0, 1")
    assert list(values)[-2:] == ["success", "reason"]
    assert status.state(now(sim), running=False) == "waiting"


def test_progress_line() -> None:
    sim = simulation()
    for _ in range(3):
        sim.advance()
    assert status.progress_line(now(sim), 41.26) == (
        "t =     0.6 s  released 0/2  goals 0/2  real-time factor   41.3x")
    assert status.progress_line(now(simulation(**{"repellent.enabled": False})), 0.0) == (
        "t =     0.0 s  stopped 0/2  goals 0/2  real-time factor    0.0x")


def test_tracked_poses_keep_the_latest_pose_and_its_arrival() -> None:
    poses = rig.TrackedPoses(2)
    assert poses.have().tolist() == [False, False]
    assert poses.ages(5.0).tolist() == [[math.inf, math.inf]]
    poses.keep(1, (0.5, 0.25, 1.0), 4.0)
    assert poses.have().tolist() == [False, True]
    assert poses.ages(5.5).tolist() == [[math.inf, 1.5]]
    assert np.isnan(poses.poses[0, 0]).all()
    assert poses.poses[0, 1].tolist() == [0.5, 0.25, 1.0]


def test_a_tracked_pose_in_another_frame_or_not_finite_is_refused_with_the_reason() -> None:
    assert rig.TrackedPoses.problem((0.5, 0.25, 1.0), "arena") is None
    assert rig.TrackedPoses.problem((0.5, 0.25, 1.0), "map") == (
        "tracked_pose (0.5, 0.25, 1.0) in frame 'map', expected finite values in 'arena'")
    assert rig.TrackedPoses.problem((math.nan, 0.25, 1.0), "arena") == (
        "tracked_pose (nan, 0.25, 1.0) in frame 'arena', expected finite values in 'arena'")


def test_lost_and_tracked_again_lines() -> None:
    was = np.array([False, True])
    now = np.array([True, False])
    assert rig.changes(ROBOTS, was, now, 1.0) == (
        ["robot_1 lost: no tracked pose for 1.0 s"], ["robot_2 tracked again"])
    assert rig.changes(ROBOTS, now, now, 1.0) == ([], [])
    assert rig.lost_robots(ROBOTS, now) == ["robot_1"]


def _tracking(sim: TrackedSimulation) -> dict[str, object]:
    """The rig-mode block of result.json as written."""
    return {"tracking": rig.tracking_record(sim.config.trial.pose_timeout_s, ROBOTS,
                                            sim.pose_lost[0], sim.pose_lost_step[0],
                                            sim.losses[0]).to_json(sim.config.dt)}


def test_the_tracking_block_of_result_json() -> None:
    sim = tracked()
    start = sim.poses.copy()
    sim.place(start)
    assert _tracking(sim) == {"tracking": {
        "pose_timeout_s": 1.0, "lost": [],
        "robots": [{"name": r, "lost": False, "lost_since_s": None, "times_lost": 0}
                   for r in ROBOTS]}}
    sim.track(start, np.array([[0.5, 1.5]]))  # robot_2's pose is too old: lost at step 1
    sim.track(start, np.array([[0.5, 2.5]]))
    assert _tracking(sim) == {"tracking": {
        "pose_timeout_s": 1.0, "lost": ["robot_2"],
        "robots": [{"name": "robot_1", "lost": False, "lost_since_s": None, "times_lost": 0},
                   {"name": "robot_2", "lost": True, "lost_since_s": 0.2, "times_lost": 1}]}}


def test_colcos_summary_refuses_a_record_of_another_schema(tmp_path) -> None:
    import subprocess

    from support import BIN

    old = tmp_path / "result.json"
    old.write_text('{"success": true, "reason": "r", "mode": "lockstep", "seed": 1}')
    done = subprocess.run([str(BIN / "colcos-summary"), str(tmp_path)], capture_output=True,
                          text=True)
    assert (done.returncode, done.stdout) == (1, "")
    assert done.stderr == (f"colcos-summary: {str(old)!r} is not a result.json of this schema "
                           "(docs/interfaces.md): missing or malformed 'finishing_time_s'\n")


def test_colcos_arena_records_an_interruption_before_it_ran(tmp_path) -> None:
    import json
    import subprocess

    from support import BIN

    done = subprocess.run([str(BIN / "colcos-arena"), "--set", "robots.count=3", "--out",
                           str(tmp_path), "--record-interruption", "launch"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    record = json.loads((tmp_path / "result.json").read_text())
    assert (record["success"], record["interrupted"], record["phase"], record["failure"],
            record["reason"], len(record["robots"]), record["finishing_time_s"]) == (
        False, True, "launch", "interrupted", "interrupted before the arena started", 3, None)


def test_the_single_trial_is_trial_0_of_its_simulation() -> None:
    trial = SingleTrial(world.load(None, WORLD), DEFAULT_SPEC)
    raw, ranges = trial.sim.readings()
    colour, proximity = trial.readings()
    assert np.array_equal(colour, raw[0]) and np.array_equal(proximity, ranges[0])
    assert trial.poses.shape == (2, 3) and np.array_equal(trial.poses, trial.sim.poses[0])
    assert trial.image().shape == (1080, 1920, 3)
    assert trial.tracking() is None and trial.lost_robots() is None
    state = trial.state()
    assert (state.robots, state.goals, state.step, state.finished, state.reason,
            state.repellent) == (2, 2, 0, False, "", True)


def test_a_rig_trial_reports_its_tracking_block() -> None:
    config = world.load(None, {**WORLD, "trial.mode": "rig", "trial.timing": "realtime",
                               "trial.pose_timeout_s": 1.0})
    trial = SingleTrial(config, DEFAULT_SPEC)
    assert trial.tracking() == result.Tracking(1.0, (), tuple(
        result.TrackedRobot(r, False, None, 0) for r in ROBOTS))
    assert trial.lost_robots() == []
