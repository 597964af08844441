"""Cost of evolving pheromones: the image and the sensing with 100 deposits.

    .venv/bin/python bench/bench_species.py

Compares, in the same run, a world whose 100 repellent deposits evaporate and diffuse with
the paper's static repellent of the same 100 deposits (the baseline), at 1920x1080:
- the time to render the screen image from zero (what the arena does once an image period
  in an evolving world; the static baseline clears its kept sum, and a line below gives
  the static case's usual cost, one new release on top of the kept sum);
- one step's sensing of 12 robots (4 colour sensors each), in screen sensing.
Every timing is the best of several repeats. Results: bench/README.md.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable

import numpy as np

from colcos_interfaces_py import world as config
from colcos_arena import pheromones, screen, sensors
from colcos_interfaces_py.spec import DEFAULT_SPEC

DEPOSITS = 100
ROBOTS = 12


def _best(fn: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _layers(cfg: config.WorldConfig, rng: np.random.Generator, t: float) -> list:
    goals = np.array([[[0.5, 0.3], [0.9, 0.5]]])
    xy = rng.uniform([0.05, 0.05], [cfg.arena.width_m - 0.05, cfg.arena.height_m - 0.05],
                     (1, DEPOSITS, 2))
    t0 = np.sort(rng.uniform(0.0, t, (1, DEPOSITS)))  # released over the run so far
    return pheromones.layers(cfg, goals, xy, np.ones((1, DEPOSITS), dtype=bool), t0)


def _image_and_sensing(cfg: config.WorldConfig, t: float) -> tuple[float, float]:
    """Best times (s) of the image from zero and of one step's sensing of ROBOTS robots."""
    layers = _layers(cfg, np.random.default_rng(1), t)

    def image() -> None:
        screen._SUMS.clear()  # a static render from zero, not the kept sum
        screen.render_layers(layers, t, cfg.arena)

    poses = np.random.default_rng(2).uniform([0.1, 0.1, -3], [1.3, 0.7, 3], (1, ROBOTS, 3))
    points = sensors.sensor_points(poses, DEFAULT_SPEC)
    return _best(image, 5), _best(lambda: sensors.layer_levels(
        points, layers, t, cfg.arena, cfg.trial.sensing, DEFAULT_SPEC), 20)


def main() -> int:
    static = config.load(None, {"robots.count": 2, "goals.grid": [2, 1]})
    evolving = config.load(None, {"robots.count": 2, "goals.grid": [2, 1],
                                  "repellent.half_life_s": 60.0,
                                  "repellent.diffusion_m2_s": 1e-5})
    t = 300.0
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          f"{DEPOSITS} repellent deposits made over {t:.0f} s, image 1920x1080")
    rows = []
    for name, cfg in (("static (the paper's)", static), ("evaporating + diffusing", evolving)):
        rows.append((name, *_image_and_sensing(cfg, t)))
    # The arena's usual static case: one new release on top of the kept sum of the others.
    layers = _layers(static, np.random.default_rng(1), t)
    before = pheromones.Layer(layers[1].spec, layers[1].channel, layers[1].sources,
                              layers[1].active.copy(), layers[1].t0)
    before.active[0, -1] = False
    added = float("inf")
    for _ in range(3):
        screen._SUMS.clear()
        screen.render_layers([layers[0], before], t, static.arena)  # 99 released: kept
        start = time.perf_counter()
        screen.render_layers(layers, t, static.arena)  # the 100th
        added = min(added, time.perf_counter() - start)
    base_render, base_sense = rows[0][1], rows[0][2]

    for name, render, sense in rows:
        print(f"  {name:26s} image {render * 1e3:7.1f} ms ({render / base_render:4.2f}x)   "
              f"sensing of {ROBOTS} robots {sense * 1e3:6.2f} ms ({sense / base_sense:4.2f}x)")
    print(f"  {'static, the 100th release':26s} image {added * 1e3:7.1f} ms "
          f"({added / base_render:4.2f}x: the kept sum of 99 plus one source's block)")
    # A continuous emitter with diffusion is NODES terms a quadrature panel: the same
    # 100 sources as emitters cost that many times more.
    emit = config.load(None, {"robots.count": 2, "goals.grid": [2, 1],
                              "repellent.emission": "continuous",
                              "repellent.diffusion_m2_s": 1e-5, "repellent.peak": 0.01})
    layers = _layers(emit, np.random.default_rng(1), t)
    render = _best(lambda: screen.render_layers(layers, t, emit.arena), 2)
    print(f"  {'continuous emitters (D>0)':26s} image {render * 1e3:7.1f} ms "
          f"({render / base_render:4.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
