"""Random streams as pure functions of the trial seed (no global RNG anywhere)."""

from __future__ import annotations

import numpy as np

_PLACEMENT = 0
_ROBOT = 1
_TRIAL = 2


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


def trial_seeds(base: int, count: int) -> list[int]:
    """The seeds of trials 0 .. ``count - 1`` of a sweep with base seed ``base``.

    Trial k's seed is drawn from ``SeedSequence(base, spawn_key=(2, k))`` (32 bits): every
    point of one sweep uses the same trial seeds (paired comparisons), and sweeps with
    different base seeds get independent sets of trials. A trial's seed is its world's
    ``trial.seed``: ``deploy.sh --seed S`` runs that one trial.
    """
    if base < 0:
        raise ValueError(f"base seed {base!r} must be >= 0")
    if count < 0:
        raise ValueError(f"trial count {count!r} must be >= 0")
    return [int(np.random.SeedSequence(base, spawn_key=(_TRIAL, k)).generate_state(1)[0])
            for k in range(count)]
