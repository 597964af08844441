"""Run directories made by the batch engine (result.json + trajectory.csv), as the arena
writes them, for the tests of tools that read runs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from colcos_arena import result, trajectory
from colcos_experiments import engine
from colcos_interfaces_py.settings import replace_path
from colcos_interfaces_py.world import load


def engine_run_dir(out: Path, overrides: dict[str, Any], t_out_s: float, seed: int) -> Path:
    """Write one engine trial of the default world with ``overrides`` into ``out``."""
    cfg = replace_path(load(None, overrides), "trial.t_out_s", t_out_s, "world")
    run = engine.run(cfg, [seed], record=True)
    assert run.trajectory is not None
    result.write(result.trial_record(run.sim, 0), out)
    trajectory.write(trajectory.from_batch(run.trajectory, run.sim.release_step, cfg.dt), out)
    return out
