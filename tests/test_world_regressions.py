"""Regression tests (each names the bug it pins)."""

from __future__ import annotations

import numpy as np

from colcos_arena import collisions, result
from colcos_interfaces_py import world as config
from colcos_experiments import engine
from colcos_arena.trial import Simulation
from colcos_interfaces_py.spec import DEFAULT_SPEC


def test_a_braked_robot_is_not_pushed_by_one_driving_into_it():
    prev = np.array([[[0.30, 0.40], [0.35, 0.40]]])
    proposed = np.array([[[0.30, 0.40], [0.33, 0.40]]])  # robot 1 drives into robot 0
    fixed = np.array([[True, False]])
    xy = collisions.resolve(prev, proposed, 0.02, 1.43, 0.8, fixed=fixed)
    assert xy[0, 0].tolist() == [0.30, 0.40]
    assert abs(np.linalg.norm(xy[0, 1] - xy[0, 0]) - 0.04) < 1e-9


def test_ablation_does_not_count_a_lost_robot_or_a_single_zero_as_stopped():
    cfg = config.load(None, {"robots.count": 2, "repellent.enabled": False})
    sim = Simulation(cfg, [1], DEFAULT_SPEC)
    sim.poses[0, :, :2] = sim.goals[0]  # both robots on goals
    sim.apply(np.zeros((1, 2, 2)))
    assert not sim.done.any()  # one zero command is not yet a stop
    sim.advance()
    sim.mark_unresponsive(0, 1)
    sim.apply(np.zeros((1, 2, 2)))
    assert sim.done.tolist() == [[True, False]]
    sim.judge()
    assert not sim.success[0]


def test_sim_time_of_a_trial_is_where_it_ended_not_where_its_batch_ended():
    cfg = config.load(None, {"robots.count": 2, "trial.t_out_s": 60.0})
    batch = engine.run(cfg, [1, 3]).sim
    for b, seed in enumerate((1, 3)):
        alone = engine.run(cfg, [seed]).sim
        assert result.trial_record(batch, b).sim_time_s == result.trial_record(
            alone, 0).sim_time_s


def test_world_checks_poses_goals_and_channels():
    import pytest

    from colcos_interfaces_py.errors import ConfigError

    cases = [
        ({"robots.count": 2, "robots.poses": [[0.01, 0.4, 0.0], [0.5, 0.4, 0.0]]},
         "world.robots.poses[0] = [0.01, 0.4]: expected the robot (radius 0.02 m) inside"),
        ({"robots.count": 2, "robots.poses": [[0.5, 0.4, 0.0], [0.52, 0.4, 0.0]]},
         "world.robots.poses[1] and [0] are 0.0200 m apart: expected >= 0.04 m"),
        ({"goals.grid": [3, 2], "goals.positions": [[0.5, 0.4]]},
         "world.goals: grid and positions are both set; expected one"),
        ({"controller.attractive_channel": "green"},
         "world.controller.attractive_channel = 'green': no pheromone is drawn in that "
         "channel (attractive: 'blue', repellent: 'red', world.species: their channel); "
         "expected one of 'red', 'blue'"),
    ]
    for overrides, message in cases:
        with pytest.raises(ConfigError) as info:
            config.load(None, overrides)
        assert message in str(info.value)
