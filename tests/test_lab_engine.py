"""The batch engine: reproducible by seed alone, and a trial's run does not depend on its batch."""

from __future__ import annotations

import numpy as np
import pytest

from colcos_experiments import engine
from colcos_arena.collisions import overlaps
from colcos_interfaces_py.world import WorldConfig, load
from colcos_interfaces_py.seeding import placement_rng, robot_rng
from colcos_interfaces_py.spec import DEFAULT_SPEC

SMALL = {"robots.count": 2, "trial.t_out_s": 60.0}


@pytest.fixture(scope="module")
def config() -> WorldConfig:
    return load(None, SMALL)


@pytest.fixture(scope="module")
def batch(config: WorldConfig) -> engine.BatchRun:
    return engine.run(config, [1, 2, 3], record=True)


@pytest.fixture(scope="module")
def singles(config: WorldConfig) -> dict[int, engine.BatchRun]:
    return {s: engine.run(config, [s], record=True) for s in (1, 2, 3)}


def _assert_same_final_state(a: engine.BatchRun, i: int, b: engine.BatchRun, j: int) -> None:
    sa, sb = a.sim, b.sim
    np.testing.assert_array_equal(sa.poses[i], sb.poses[j])
    assert sa.success[i] == sb.success[j]
    assert sa.finish_step[i] == sb.finish_step[j]
    np.testing.assert_array_equal(sa.released[i], sb.released[j])
    np.testing.assert_array_equal(sa.release_xy[i], sb.release_xy[j])
    np.testing.assert_array_equal(sa.release_step[i], sb.release_step[j])
    np.testing.assert_array_equal(sa.stop_step[i], sb.stop_step[j])
    assert sa.verdict(i) == sb.verdict(j)


def test_same_seeds_give_identical_runs(config: WorldConfig, batch: engine.BatchRun) -> None:
    again = engine.run(config, [1, 2, 3], record=True)
    for t in range(3):
        _assert_same_final_state(batch, t, again, t)
    assert batch.trajectory is not None and again.trajectory is not None
    np.testing.assert_array_equal(batch.trajectory, again.trajectory)


def test_batch_equals_each_trial_alone(batch: engine.BatchRun,
                                       singles: dict[int, engine.BatchRun]) -> None:
    assert batch.trajectory is not None
    for t, seed in enumerate((1, 2, 3)):
        alone = singles[seed]
        assert alone.sim.seeds == (seed,)
        _assert_same_final_state(batch, t, alone, 0)
        assert alone.trajectory is not None
        steps = alone.trajectory.shape[0]
        np.testing.assert_array_equal(batch.trajectory[:steps, t], alone.trajectory[:, 0])
        # After its own end the trial stands still while the rest of the batch runs on.
        np.testing.assert_array_equal(batch.trajectory[steps - 1:, t],
                                      np.broadcast_to(alone.trajectory[-1, 0],
                                                      batch.trajectory[steps - 1:, t].shape))


def test_batch_order_does_not_matter(config: WorldConfig, batch: engine.BatchRun) -> None:
    shuffled = engine.run(config, [3, 1, 2])
    for t, seed in enumerate((3, 1, 2)):
        _assert_same_final_state(shuffled, t, batch, seed - 1)


def test_small_world_outcomes_are_pinned(batch: engine.BatchRun, config: WorldConfig) -> None:
    # Mixed outcomes in one batch (what makes the batch test meaningful): seed 3 succeeds
    # before T_out; seeds 1 and 2 time out at T_out = 60 s (step 300 at 5 Hz).
    sim = batch.sim
    assert sim.finished.all()
    end = round(config.trial.t_out_s / config.dt)
    for t in range(3):
        if sim.success[t]:
            assert 0 < sim.finish_step[t] < end
            assert sim.released[t].all()
            assert sim.verdict(t).reason == "every goal holds exactly one released robot"
            assert sorted(g for g in sim.assigned()[t]) == [0, 1]
        else:
            assert sim.finish_step[t] == end
            assert sim.verdict(t).reason.startswith("time-out")
    assert sim.success.any() and not sim.success.all()


def test_trajectories_obey_the_physics(batch: engine.BatchRun, config: WorldConfig) -> None:
    traj = batch.trajectory
    assert traj is not None
    xy = traj[..., :2]
    r = DEFAULT_SPEC.radius_m
    assert not overlaps(xy, r).any()
    assert np.all((xy[..., 0] >= r) & (xy[..., 0] <= config.arena.width_m - r))
    assert np.all((xy[..., 1] >= r) & (xy[..., 1] <= config.arena.height_m - r))
    # No faster than the wheel limit (10 rad/s * 1 cm = 10 cm/s), per control step.
    step = np.linalg.norm(np.diff(xy, axis=0), axis=-1)
    limit = DEFAULT_SPEC.max_wheel_speed_rad_s * DEFAULT_SPEC.wheel_radius_m * config.dt
    assert step.max() <= limit + 1e-12
    # Released robots stay where they released.
    sim = batch.sim
    for t in range(3):
        for i in np.flatnonzero(sim.released[t]):
            k = sim.release_step[t, i]
            np.testing.assert_array_equal(traj[k:, t, i, :2],
                                          np.broadcast_to(sim.release_xy[t, i],
                                                          traj[k:, t, i, :2].shape))


def test_batch_with_contacts_equals_each_trial_alone() -> None:
    # 12 robots: seeds 7 and 18 have robots pushing each other in the first 40 s.
    cfg = load(None, {"robots.count": 12, "trial.t_out_s": 40.0})
    batch = engine.run(cfg, [7, 18, 1], record=True)
    assert batch.trajectory is not None
    xy = batch.trajectory[..., :2]
    d = np.linalg.norm(xy[..., :, None, :] - xy[..., None, :, :], axis=-1) + np.eye(12)
    touching = (d < 2 * DEFAULT_SPEC.radius_m + 1e-6).any(axis=(0, 2, 3))
    assert touching.tolist()[:2] == [True, True]
    for t, seed in enumerate((7, 18, 1)):
        alone = engine.run(cfg, [seed], record=True)
        _assert_same_final_state(batch, t, alone, 0)
        assert alone.trajectory is not None
        np.testing.assert_array_equal(batch.trajectory[:len(alone.trajectory), t],
                                      alone.trajectory[:, 0])


def test_ablation_is_reproducible_and_batch_independent() -> None:
    cfg = load(None, {**SMALL, "repellent.enabled": False, "trial.t_out_s": 30.0})
    batch = engine.run(cfg, [4, 5])
    assert not batch.sim.released.any()
    for t, seed in enumerate((4, 5)):
        _assert_same_final_state(batch, t, engine.run(cfg, [seed]), 0)


def test_analytic_sensing_batch_independent() -> None:
    cfg = load(None, {**SMALL, "trial.sensing": "analytic", "trial.t_out_s": 30.0})
    batch = engine.run(cfg, [2, 9])
    for t, seed in enumerate((2, 9)):
        _assert_same_final_state(batch, t, engine.run(cfg, [seed]), 0)


def test_robot_streams_draw_robot_rng_step_by_step() -> None:
    seeds, robots = [5, 7], 3
    streams = engine.RobotStreams(seeds, robots)
    reference = [[robot_rng(s, i + 1) for i in range(robots)] for s in seeds]
    for _ in range(engine._BLOCK + 90):  # across a block boundary
        u = streams.draw()
        assert u.shape == (2, 3, 4)
        expected = np.array([[rng.random(4) for rng in row] for row in reference])
        np.testing.assert_array_equal(u, expected)


def test_streams_are_distinct_per_robot_and_trial() -> None:
    draws = [robot_rng(s, i).random(4) for s in (1, 2) for i in (1, 2, 3)]
    draws.append(placement_rng(1).random(4))
    flat = np.array(draws)
    assert len({tuple(row) for row in flat}) == len(draws)
    np.testing.assert_array_equal(robot_rng(3, 2).random(8), robot_rng(3, 2).random(8))
    with pytest.raises(ValueError, match=r"robot index 0 must be >= 1"):
        robot_rng(3, 0)
    with pytest.raises(ValueError, match=r"seed -1 must be >= 0"):
        placement_rng(-1)


def test_progress_callback_sees_every_step(config: WorldConfig) -> None:
    seen: list[int] = []
    run = engine.run(config, [3], progress=lambda sim: seen.append(sim.step))
    assert seen == list(range(int(run.sim.finish_step[0]) + 1))
    assert run.trajectory is None


@pytest.mark.parametrize("robots", range(1, 14))
def test_every_robot_count_deploys_on_its_default_goal_layout(robots: int) -> None:
    from colcos_arena import placement

    cfg = load(None, {"robots.count": robots, "trial.t_out_s": 120.0})
    run = engine.run(cfg, [1, 2])
    sim = run.sim
    assert sim.goals.shape == (2, robots, 2) and sim.poses.shape == (2, robots, 3)
    np.testing.assert_array_equal(sim.goals[0], placement.goal_positions(cfg))
    assert sim.finished.all() and (sim.finish_step <= 600).all()
    for b in range(2):
        verdict = sim.verdict(b)
        assert verdict.success == bool(sim.success[b])
        assert verdict.failure == ("" if verdict.success else "time-out")
    alone = engine.run(cfg, [2]).sim  # the batch changes nothing in a trial
    assert (alone.success[0], alone.finish_step[0]) == (sim.success[1], sim.finish_step[1])
    if robots == 1:
        assert sim.success.tolist() == [True, True]  # one robot, one goal: it finds it
