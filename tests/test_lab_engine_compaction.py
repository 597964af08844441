"""The batch engine drops finished trials from its working batch: no trial's outcome changes,
against the whole batch kept (record=True) and against each seed run alone."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from colcos_experiments import engine
from colcos_interfaces_py.world import WorldConfig, load
from colcos_arena.trial import PER_TRIAL, Simulation
from colcos_experiments.engine import subset, update
from colcos_interfaces_py.settings import replace_path
from colcos_interfaces_py.spec import DEFAULT_SPEC

SEEDS = [1, 2, 3, 4, 5, 6, 7, 8]


@pytest.fixture(scope="module")
def config() -> WorldConfig:
    cfg = load(None, {"robots.count": 2})
    return replace_path(cfg, "trial.t_out_s", 120.0, "world")


@pytest.fixture(scope="module")
def compacted(config: WorldConfig) -> tuple[engine.BatchRun, list[int]]:
    sizes: list[int] = []
    run = engine.run(config, SEEDS, progress=lambda sim: sizes.append(len(sim.seeds)))
    return run, sizes


@pytest.fixture(scope="module")
def whole(config: WorldConfig) -> tuple[engine.BatchRun, list[int]]:
    sizes: list[int] = []
    run = engine.run(config, SEEDS, record=True,
                     progress=lambda sim: sizes.append(len(sim.seeds)))
    return run, sizes


def _outcome(sim: Simulation, t: int) -> dict[str, object]:
    return {"seed": sim.seeds[t], "success": bool(sim.success[t]),
            "finished": bool(sim.finished[t]), "finish_step": int(sim.finish_step[t]),
            "release_step": sim.release_step[t].tolist(), "stop_step": sim.stop_step[t].tolist(),
            "released": sim.released[t].tolist(), "responsive": sim.responsive[t].tolist(),
            "verdict": sim.verdict(t)}


def _assert_same_trial(a: Simulation, i: int, b: Simulation, j: int) -> None:
    assert _outcome(a, i) == _outcome(b, j)
    np.testing.assert_array_equal(a.poses[i], b.poses[j])  # bit for bit
    np.testing.assert_array_equal(a.release_xy[i], b.release_xy[j])
    np.testing.assert_array_equal(a.wheels[i], b.wheels[j])


def test_trials_finish_at_different_times(compacted: tuple[engine.BatchRun, list[int]],
                                          config: WorldConfig) -> None:
    sim = compacted[0].sim
    assert sim.finished.all()
    assert len(set(sim.finish_step.tolist())) >= 6  # the batch really thins out over time
    assert sim.success.any() and not sim.success.all()
    timeout = round(config.trial.t_out_s / config.dt)
    assert (sim.finish_step[~sim.success] == timeout).all()


def test_the_working_batch_shrinks_only_without_record(
        compacted: tuple[engine.BatchRun, list[int]],
        whole: tuple[engine.BatchRun, list[int]]) -> None:
    sizes = compacted[1]
    assert sizes[0] == len(SEEDS) and min(sizes) < len(SEEDS) // 2
    assert sizes == sorted(sizes, reverse=True)
    assert len(set(sizes)) >= 3  # dropped more than once
    assert set(whole[1]) == {len(SEEDS)}
    assert compacted[0].trajectory is None


def test_compacted_run_equals_the_whole_batch(compacted: tuple[engine.BatchRun, list[int]],
                                              whole: tuple[engine.BatchRun, list[int]]) -> None:
    a, b = compacted[0].sim, whole[0].sim
    assert a.seeds == b.seeds == tuple(SEEDS)
    for t in range(len(SEEDS)):
        _assert_same_trial(a, t, b, t)
    assert a.step == b.step == int(b.finish_step.max())


def test_the_record_ends_with_every_trial_final_poses(
        whole: tuple[engine.BatchRun, list[int]]) -> None:
    run = whole[0]
    assert run.trajectory is not None
    assert run.trajectory.shape == (run.sim.finish_step.max() + 1, len(SEEDS), 2, 3)
    for t, end in enumerate(run.sim.finish_step):
        np.testing.assert_array_equal(run.trajectory[end, t], run.sim.poses[t])
        # A finished trial stands still for the rest of the record.
        np.testing.assert_array_equal(run.trajectory[end:, t],
                                      np.broadcast_to(run.sim.poses[t],
                                                      run.trajectory[end:, t].shape))


def test_compacted_run_equals_each_seed_alone(compacted: tuple[engine.BatchRun, list[int]],
                                              config: WorldConfig) -> None:
    for t, seed in enumerate(SEEDS):
        alone = engine.run(config, [seed]).sim
        _assert_same_trial(compacted[0].sim, t, alone, 0)


def test_subset_and_update_round_trip(config: WorldConfig) -> None:
    seeds = [11, 12, 13, 14]
    rng = np.random.default_rng(5)
    wheels = rng.uniform(-6.0, 10.0, size=(len(seeds), 2, 2))
    wheels[2, 1] = 0.0  # trial 2's robot 2 stands still and releases
    full = Simulation(config, seeds, DEFAULT_SPEC)
    sim = Simulation(config, seeds, DEFAULT_SPEC)
    before = copy.deepcopy({name: getattr(sim, name) for name in PER_TRIAL})
    trials = np.array([3, 2])
    sub = subset(sim, trials)
    assert sub.seeds == (14, 13)
    for name in PER_TRIAL:
        np.testing.assert_array_equal(getattr(sub, name), getattr(sim, name)[trials])
        assert not np.shares_memory(getattr(sub, name), getattr(sim, name)), name

    def drive(s: Simulation, w: np.ndarray, steps: int, releases: list[int]) -> None:
        for _ in range(steps):
            s.readings()
            s.apply(w)
            for b in releases:
                s.release(b, 1)
            s.judge()
            s.advance()

    drive(full, wheels, 12, [2])
    drive(sub, wheels[trials], 12, [1])  # trial 2 is row 1 of the subset
    for name in PER_TRIAL:  # the subset ran exactly as those trials of the whole batch
        np.testing.assert_array_equal(getattr(sub, name), getattr(full, name)[trials], name)
        np.testing.assert_array_equal(getattr(sim, name), before[name], name)  # untouched
    assert sub.released[1, 1] and sub.release_step[1, 1] == 0 and sub.field_version == 1

    update(sim, trials, sub)
    assert sim.step == sub.step == full.step == 12
    assert sim.field_version == sub.field_version
    for name in PER_TRIAL:
        got = getattr(sim, name)
        np.testing.assert_array_equal(got[trials], getattr(full, name)[trials], name)
        np.testing.assert_array_equal(got[[0, 1]], before[name][[0, 1]], name)
    np.testing.assert_array_equal(sim.poses[[3, 2]], sub.poses)
    assert sim.seeds == tuple(seeds)
