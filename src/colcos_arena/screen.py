"""The screen: the rendered pheromone image (eq. 8), one value per pixel centre.

The pixel geometry (image row 0 is the arena's far edge, y = height) is in
:mod:`colcos_interfaces_py.screen`.
Channels follow the paper's text (erratum 1): red = repellent, green free, blue = attractive.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from colcos_arena import evolution
from colcos_interfaces_py.screen import pixel_axes
from colcos_interfaces_py.world import ArenaConfig, PheromoneConfig
from colcos_arena.field import cutoff_m, gaussian, in_reach, levels, screen_value
from colcos_arena.pheromones import Layer, by_channel


# The last sums of ``_channel_levels``, one per (spec, arena), at most _KEPT_SUMS, the
# newest last: (indices of the active sources, their positions, the float sum). A later
# call whose active sources extend one by higher indices only adds the new ones' blocks:
# the very same additions, in the same order, as a sum from zero (so every pixel stays
# equal to what the sensors read).
_SUMS: dict[tuple[PheromoneConfig, ArenaConfig], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
_KEPT_SUMS = 3  # one a screen channel: a layer on each can extend its own


def _channel_levels(sources: np.ndarray, active: np.ndarray, spec: PheromoneConfig,
                    arena: ArenaConfig, reuse: bool = False) -> np.ndarray:
    """Levels of one pheromone type at every pixel centre, ``[H, W]``.

    Each source adds its separable terms only over the pixels inside its cut-off (the
    same sum, term for term, as ``field.field`` at those pixel centres), in source order.
    With ``reuse``, a render that only adds sources after the last such render's (a new
    release, as a run goes) starts from that render's sum.
    """
    centres_x, centres_y = pixel_axes(arena)
    reach = cutoff_m(spec)
    indices = np.flatnonzero(active)
    positions = np.array(sources[indices], dtype=np.float64)
    done, last = 0, _SUMS.get((spec, arena)) if reuse else None
    if last is not None and last[0].size <= indices.size \
            and np.array_equal(last[0], indices[:last[0].size]) \
            and np.array_equal(last[1], positions[:last[0].size]):
        done, total = last[0].size, last[2]  # extended in place: the cache owns it
    else:
        total = np.zeros((arena.pixels_y, arena.pixels_x))
    for s in indices[done:]:
        dx = centres_x - sources[s, 0]
        dy = centres_y - sources[s, 1]
        c = np.flatnonzero(np.abs(dx) <= reach)
        r = np.flatnonzero(np.abs(dy) <= reach)
        if c.size == 0 or r.size == 0:
            continue
        block = (slice(r[0], r[-1] + 1), slice(c[0], c[-1] + 1))
        bx, by = dx[block[1]][None, :], dy[block[0]][:, None]
        total[block] += np.where(in_reach(bx * bx + by * by, spec), gaussian(bx, by, spec), 0.0)
    if reuse:
        _SUMS.pop((spec, arena), None)
        _SUMS[(spec, arena)] = (indices, positions, total)
        while len(_SUMS) > _KEPT_SUMS:  # the oldest goes: 16 MB each at 1920x1080
            del _SUMS[next(iter(_SUMS))]
    return levels(total)


@functools.lru_cache(maxsize=4)
def _layer(sources: bytes, count: int, spec: PheromoneConfig, arena: ArenaConfig) -> np.ndarray:
    xy = np.frombuffer(sources, dtype=np.float64).reshape(count, 2)
    layer = screen_value(_channel_levels(xy, np.ones(count, dtype=bool), spec, arena))
    layer.setflags(write=False)
    return layer


def static_layer(sources: np.ndarray, spec: PheromoneConfig, arena: ArenaConfig) -> np.ndarray:
    """The 8-bit screen channel ``[H, W]`` of sources that are all active (e.g. the goals).

    Cached: the goals' layer is the same for every image and every trial of a world.
    """
    sources = np.ascontiguousarray(sources, dtype=np.float64)
    return _layer(sources.tobytes(), sources.shape[0], spec, arena)


def render_layers(layers: Sequence[Layer], t: float, arena: ArenaConfig) -> np.ndarray:
    """The screen image ``[H, W, 3]`` uint8 at sim time ``t`` of layers of one trial (batch
    axis of length 1); layers on the same channel add up before the screen saturates."""
    image = np.zeros((arena.pixels_y, arena.pixels_x, 3), dtype=np.uint8)
    for channel, group in by_channel(layers).items():
        live = [one for one in group if one.present(t).any()]
        if not live:
            continue
        if len(live) == 1 and not live[0].spec.evolves:
            one = live[0]
            if one.fixed:
                image[..., channel] = static_layer(one.sources[0], one.spec, arena)
            else:
                image[..., channel] = screen_value(_channel_levels(
                    one.sources[0], one.present(t)[0], one.spec, arena, reuse=True))
            continue
        total = _layer_levels(live[0], t, arena)
        for one in live[1:]:
            total += _layer_levels(one, t, arena)
        image[..., channel] = screen_value(total)
    return image


def _layer_levels(layer: Layer, t: float, arena: ArenaConfig) -> np.ndarray:
    """Float levels ``[H, W]`` of one trial's layer at every pixel centre."""
    if not layer.spec.evolves:
        return _channel_levels(layer.sources[0], layer.present(t)[0], layer.spec, arena)
    xs, ys = pixel_axes(arena)
    return levels(evolution.grid(xs, ys, layer.sources[0], layer.t0[0], layer.active[0],
                                 layer.spec, t))
