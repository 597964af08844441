"""bench/baseline.py's per-robot Python loop follows the batch engine step for step, so the
speed comparison in bench/ compares the same model."""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np
import pytest

from colcos_experiments import engine
from colcos_interfaces_py.world import WorldConfig, load
from colcos_interfaces_py.settings import replace_path
from colcos_interfaces_py.spec import DEFAULT_SPEC

STEPS = 50


@pytest.fixture(scope="module")
def baseline(bench_module: Callable[[str], ModuleType]) -> ModuleType:
    return bench_module("baseline")


@pytest.fixture(scope="module")
def paper() -> WorldConfig:
    # The paper's world; T_out only ends the trial, here right after the compared steps.
    return replace_path(load(None), "trial.t_out_s", STEPS / load(None).trial.control_rate_hz,
                        "world")


@pytest.mark.parametrize("seed", [1, 2])
def test_loop_world_reproduces_the_engine(baseline: ModuleType, paper: WorldConfig,
                                          seed: int) -> None:
    run = engine.run(paper, [seed], record=True)
    assert run.trajectory is not None and run.trajectory.shape == (STEPS + 1, 1, 6, 3)
    loop = baseline.LoopWorld(paper, seed, DEFAULT_SPEC)
    np.testing.assert_array_equal(loop.poses(), run.trajectory[0, 0])  # same start
    for k in range(1, STEPS + 1):
        loop.step()
        np.testing.assert_allclose(loop.poses(), run.trajectory[k, 0], rtol=0, atol=1e-12,
                                   err_msg=f"seed {seed}, step {k}")
    assert np.abs(run.trajectory[STEPS, 0, :, :2] - run.trajectory[0, 0, :, :2]).max() > 0.05
    # The releases (and so the repellent the robots sense) agree too.
    released = run.sim.released[0]
    assert [r.released for r in loop.robots] == released.tolist()
    assert released.any()
    made = np.flatnonzero(released)  # in the order they were made, as the layer sums them
    made = made[np.argsort(run.sim.release_step[0, made], kind="stable")]
    np.testing.assert_allclose(loop.releases, run.sim.release_xy[0, made], rtol=0, atol=1e-12)
