"""Random streams as pure functions of the trial seed (no global RNG anywhere)."""

from __future__ import annotations

import numpy as np

_PLACEMENT = 0
_ROBOT = 1


def _generator(seed: int, *key: int) -> np.random.Generator:
    if seed < 0:
        raise ValueError(f"seed {seed!r} must be >= 0")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


def placement_rng(seed: int) -> np.random.Generator:
    """Stream for the trial's initial placement (robots' poses)."""
    return _generator(seed, _PLACEMENT)


def robot_rng(seed: int, index: int) -> np.random.Generator:
    """Stream of robot ``index`` (1-based) in trial ``seed``: what its controller draws."""
    if index < 1:
        raise ValueError(f"robot index {index!r} must be >= 1")
    return _generator(seed, _ROBOT, index)
