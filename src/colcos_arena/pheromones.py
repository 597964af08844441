"""The pheromone species of a world, as layers of deposits that sensing and the screen read.

A layer is one species' deposits in a batch of trials: where they are, which exist, when
each was made, and the screen channel the species is drawn in. The paper's world has two:
the attractive one on the goals (blue) and the repellent one where robots released (red).
``WorldConfig.species`` adds any number more. Species on the same channel add up before the
screen saturates. A static species (the paper's case) is eq. 3 (``field.field``); one that
evaporates, diffuses or emits continuously follows ``evolution``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_arena import evolution
from colcos_interfaces_py.world import PheromoneConfig, Source, WorldConfig
from colcos_arena.field import field
from colcos_interfaces_py.spec import BLUE, RED


@dataclass(frozen=True)
class Layer:
    """One species' deposits in a batch of trials."""

    spec: PheromoneConfig
    channel: int  # RED, GREEN or BLUE (colcos_interfaces_py.spec)
    sources: np.ndarray  # [B, S, 2] positions (m)
    active: np.ndarray  # [B, S] which deposits exist
    t0: np.ndarray  # [B, S] sim time (s) each was made
    fixed: bool = False  # the same sources, all active from t = 0, in every trial (goals)

    def present(self, t: float | np.ndarray) -> np.ndarray:
        """``[B, S]`` deposits that exist at sim time ``t`` (or ``[B]``): active and made
        by then."""
        t = np.broadcast_to(np.asarray(t, dtype=np.float64), self.active.shape[:1])
        return self.active & (self.t0 <= t[:, None])

    def at(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Field ``[B, P]`` (full-scale units) at ``points[B, P, 2]`` at sim time ``t``
        (or ``[B]``: each trial's)."""
        if self.spec.evolves:
            return evolution.field(points, self.sources, self.t0, self.active, self.spec, t)
        return field(points, self.sources, self.present(t), self.spec)


def paper_layers(attractive: PheromoneConfig, repellent: PheromoneConfig, goals: np.ndarray,
                 release_xy: np.ndarray, released: np.ndarray,
                 release_t0: np.ndarray) -> list[Layer]:
    """The paper's two species: ``attractive`` on the goals ``[B, G, 2]`` from t = 0 (blue)
    and, if enabled, ``repellent`` at the releases (positions ``[B, N, 2]``, which robots
    released ``[B, N]``, when ``[B, N]``; red)."""
    out = [Layer(attractive, BLUE, goals, np.ones(goals.shape[:2], dtype=bool),
                 np.zeros(goals.shape[:2]), fixed=True)]
    if repellent.enabled:
        out.append(release_layer(repellent, RED, release_xy, released, release_t0))
    return out


def release_layer(spec: PheromoneConfig, channel: int, release_xy: np.ndarray,
                  released: np.ndarray, release_t0: np.ndarray) -> Layer:
    """The layer of the robots' releases ``[B, N, 2]``, its deposits in the order they were
    made (:func:`release_order`).

    Every sum over a layer's deposits (sensing and the screen) goes in layer order, so each
    new release comes last and the screen adds just its term to the last image's sum, the
    same additions as a sum from zero (``screen._channel_levels``), whichever robot it is.
    (``Simulation`` keeps its releases in that order already: then nothing is moved.)
    """
    when = np.where(released, release_t0, np.inf)
    if when.shape[1] < 2 or (when[:, 1:] >= when[:, :-1]).all():  # in order already
        return Layer(spec, channel, release_xy, released, release_t0)
    batch, robots = when.shape
    order = release_order(released, release_t0)
    order += np.arange(0, batch * robots, robots)[:, None]  # flat: take is the fast gather
    order = order.reshape(-1)
    return Layer(spec, channel, release_xy.reshape(-1, 2).take(order, axis=0).reshape(
                     release_xy.shape),
                 released.reshape(-1).take(order).reshape(when.shape),
                 release_t0.reshape(-1).take(order).reshape(when.shape))


def release_order(released: np.ndarray, when: np.ndarray) -> np.ndarray:
    """``[B, N]`` each trial's robots in the order their deposits were made: by ``when``
    (time or step of the release), robots of the same ``when`` by number, robots that have
    not released (``released[B, N]`` false) last, by number."""
    return np.argsort(np.where(released, when, np.inf), axis=1, kind="stable")


def layers(config: WorldConfig, goals: np.ndarray, release_xy: np.ndarray,
           released: np.ndarray, release_t0: np.ndarray) -> list[Layer]:
    """Every enabled species of ``config`` as layers: :func:`paper_layers`, then
    ``config.species`` (same arguments)."""
    batch = goals.shape[0]
    every_goal = np.ones(goals.shape[:2], dtype=bool)
    at_start = np.zeros(goals.shape[:2])
    out = paper_layers(config.attractive, config.repellent, goals, release_xy, released,
                       release_t0)
    for species in config.species:
        if not species.enabled:
            continue
        channel = species.channel.index
        if species.source is Source.GOALS:
            out.append(Layer(species, channel, goals, every_goal, at_start, fixed=True))
        elif species.source is Source.RELEASE:
            out.append(release_layer(species, channel, release_xy, released, release_t0))
        else:
            points = np.array(species.points, dtype=np.float64).reshape(-1, 3)
            shape = (batch, points.shape[0])
            out.append(Layer(species, channel, np.broadcast_to(points[:, :2], shape + (2,)),
                             np.ones(shape, dtype=bool), np.broadcast_to(points[:, 2], shape),
                             fixed=bool((points[:, 2] <= 0.0).all())))
    return out


def by_channel(layers: Sequence[Layer]) -> dict[int, list[Layer]]:
    """The layers grouped by screen channel, in their order."""
    groups: dict[int, list[Layer]] = {}
    for layer in layers:
        groups.setdefault(layer.channel, []).append(layer)
    return groups


def evolving(config: WorldConfig) -> bool:
    """Whether the field changes with time, not only at releases: a species evaporates,
    diffuses or emits, or has listed points that appear after t = 0."""
    specs = [config.attractive] + ([config.repellent] if config.repellent.enabled else []) \
        + [s for s in config.species if s.enabled]
    later = any(s.source is Source.POINTS and any(p[2] > 0.0 for p in s.points)
                for s in config.species if s.enabled)
    return later or any(s.evolves for s in specs)


def image_epoch(config: WorldConfig, t: float) -> int:
    """Which image period ``t`` falls in (an evolving world re-renders once a period)."""
    return math.floor(t / config.trial.image_period_s + 1e-9)


def image_steps(config: WorldConfig, step: int, release_step: np.ndarray) -> np.ndarray:
    """``[B]`` the step whose field the screen shows at ``step``: the screen is re-rendered
    at the first step of each image period and at each release (``release_step[B, N]``,
    -1: none), and shows that field until the next. Sensors in screen sensing read it."""
    dt = config.dt
    epoch = image_epoch(config, step * dt)
    first = max(0, math.floor(epoch * config.trial.image_period_s / dt) - 1)
    while image_epoch(config, first * dt) != epoch:  # the first step of this period
        first += 1
    released = np.where(release_step <= step, release_step, -1)
    latest: NDArray[np.int64] = released.max(axis=-1, initial=-1)
    return np.maximum(latest, first)
