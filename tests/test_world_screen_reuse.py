"""The repellent layer's sum is reused across renders when a release only adds sources
after the last render's (a run's releases always do: deposits sum in the order they were
made), and the image is exactly the image rendered from zero."""

from __future__ import annotations

import numpy as np
import pytest

from colcos_interfaces_py import world as world_config
from colcos_arena import pheromones, screen, sensors
from colcos_interfaces_py.world import ArenaConfig, PheromoneConfig
from colcos_interfaces_py.screen import pixel_of
from colcos_arena.trial import Simulation
from colcos_experiments import engine
from colcos_interfaces_py.spec import DEFAULT_SPEC, RED
from paper_species import render

ARENA = ArenaConfig()  # 1920 x 1080
SMALL = ArenaConfig(width_m=0.48, height_m=0.32, pixels_x=240, pixels_y=160)
ATTRACTIVE = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06, peak=1.0)
REPELLENT = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3)


def _render(sources: np.ndarray, active: np.ndarray, arena: ArenaConfig) -> np.ndarray:
    goals = np.array([[0.1, 0.1], [0.3, 0.2]])
    return render(goals, sources, active, ATTRACTIVE, REPELLENT, arena)


def _from_zero(sources: np.ndarray, active: np.ndarray, arena: ArenaConfig) -> np.ndarray:
    screen._SUMS.clear()
    image = _render(sources, active, arena)
    screen._SUMS.clear()
    return image


@pytest.mark.parametrize("order", [[0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0], [2, 0, 4, 1, 5, 3]])
def test_renders_after_each_release_equal_renders_from_zero(order: list[int]) -> None:
    rng = np.random.default_rng(7)
    sources = rng.uniform([0.0, 0.0], [SMALL.width_m, SMALL.height_m], size=(6, 2))
    active = np.zeros(6, dtype=bool)
    screen._SUMS.clear()
    for robot in order:
        active[robot] = True
        assert np.array_equal(_render(sources, active, SMALL),
                              _from_zero(sources, active, SMALL))
        _render(sources, active, SMALL)  # the cache now holds this render's sum


def test_a_later_source_extends_the_last_sum_in_place_and_an_earlier_one_starts_over():
    # All made at t = 0 (paper_species.render): the layer keeps the robots' order, so a source
    # before the last sum's last one means a sum from zero. (A run's releases come at
    # later times and so always come last: see the next test.)
    sources = np.array([[0.1, 0.1], [0.2, 0.1], [0.3, 0.2], [0.4, 0.3]])
    screen._SUMS.clear()
    _render(sources, np.array([True, True, False, False]), SMALL)
    (indices, positions, total), = screen._SUMS.values()
    assert indices.tolist() == [0, 1] and positions.tolist() == sources[:2].tolist()
    _render(sources, np.array([True, True, False, True]), SMALL)
    (indices, positions, extended), = screen._SUMS.values()
    assert positions.tolist() == sources[[0, 1, 3]].tolist()
    assert extended is total  # only robot 3's source was added
    _render(sources, np.array([True, True, True, True]), SMALL)  # 2 < 3: summed from zero
    (indices, positions, fresh), = screen._SUMS.values()
    assert positions.tolist() == sources.tolist() and fresh is not total


@pytest.mark.parametrize("order", [[3, 0, 5, 1, 4, 2], [5, 4, 3, 2, 1, 0]])
def test_a_runs_releases_in_any_robot_order_each_extend_the_last_sum(order: list[int]) -> None:
    """Deposits sum in the order they were made (pheromones.release_layer), so each release
    adds one source's term to the kept sum, whichever robot made it; the image still equals
    the image from zero, and the screen sensors still read exactly its pixels."""
    config = world_config.load(None)
    sim = Simulation(config, [1], DEFAULT_SPEC)
    screen._SUMS.clear()
    sim.image(0)
    last = None
    for robot in order:
        sim.step += 1  # one release a step, as robots stop one after the other
        assert sim.release(0, robot) is None  # released
        image = sim.image(0)
        (_, positions, total), = screen._SUMS.values()
        assert last is None or total is last  # extended in place
        assert positions[-1].tolist() == sim.poses[0, robot, :2].tolist()
        last = total
        cached = screen._SUMS.copy()
        screen._SUMS.clear()
        assert np.array_equal(image, sim.image(0))  # the image from zero
        screen._SUMS.update(cached)
    row, col = pixel_of(sensors.sensor_points(sim.poses, DEFAULT_SPEC), config.arena)
    red = sim.readings()[0][0, :, :, RED]
    assert red.min() > 0  # every sensor lies in some repellent
    assert np.array_equal(red, sensors.counts(image[row, col].astype(np.float64)[0],
                                              DEFAULT_SPEC)[..., RED])


def test_a_moved_source_is_not_taken_from_the_cache():
    sources = np.array([[0.1, 0.1], [0.2, 0.1]])
    active = np.array([True, True])
    screen._SUMS.clear()
    _render(sources, active, SMALL)
    moved = sources.copy()
    moved[1] = [0.4, 0.3]
    assert np.array_equal(_render(moved, active, SMALL), _from_zero(moved, active, SMALL))


def test_full_screen_releases_in_order_equal_renders_from_zero() -> None:
    sources = np.array([[0.3, 0.2], [0.7, 0.4], [1.1, 0.6]])
    active = np.zeros(3, dtype=bool)
    screen._SUMS.clear()
    for robot in range(3):
        active[robot] = True
        assert np.array_equal(_render(sources, active, ARENA),
                              _from_zero(sources, active, ARENA))
        _render(sources, active, ARENA)


def test_the_simulation_keeps_its_deposits_in_the_order_made() -> None:
    sim = Simulation(world_config.load(None), [1, 2], DEFAULT_SPEC)
    sim.poses[..., :2] += np.arange(6)[:, None] * 0.01  # every robot somewhere else
    for step, robots in ((2, [4]), (5, [3, 1]), (7, [0])):  # two requests in one step
        sim.step = step
        assert sim.release_all(np.zeros(len(robots), dtype=int), np.array(robots)) == \
            [None] * len(robots)
    order = [4, 1, 3, 0, 2, 5]  # by step, the same step by number, the rest last
    assert sim.deposit_made[0].tolist() == [True] * 4 + [False] * 2
    assert sim.deposit_step[0].tolist() == [2, 5, 5, 7, -1, -1]
    assert sim.deposit_xy[0].tolist() == sim.release_xy[0, order].tolist()
    assert not sim.deposit_made[1].any()  # the other trial released nothing
    sub = engine.subset(sim, np.array([0]))  # the engine's compaction carries them
    assert sub.deposit_step.tolist() == [[2, 5, 5, 7, -1, -1]]
    layer = pheromones.release_layer(REPELLENT, RED, sim.release_xy, sim.released,
                                     sim.release_step.astype(float))
    assert np.array_equal(layer.sources, sim.deposit_xy)  # the same order as the layer's


def test_two_species_that_follow_the_releases_each_extend_their_own_sum() -> None:
    # The repellent (red) and a static green species also laid at every release, wider:
    # each channel keeps its own sum, so neither starts from zero at the next release.
    config = world_config.load(None, {"species": [{
        "name": "trail", "source": "release", "channel": "green",
        "sigma_x_m": 0.09, "sigma_y_m": 0.09}]})
    sim = Simulation(config, [1], DEFAULT_SPEC)
    screen._SUMS.clear()
    sim.image(0)
    kept = None
    for robot in (2, 0, 4):
        sim.step += 1
        assert sim.release(0, robot) is None  # released
        image = sim.image(0)
        sums = {key[0].sigma_x_m: total for key, (_, _, total) in screen._SUMS.items()}
        assert sorted(sums) == [0.075, 0.09]  # the repellent's and the trail's
        assert kept is None or all(sums[k] is kept[k] for k in sums)  # both extended
        kept = sums
        cached = screen._SUMS.copy()
        screen._SUMS.clear()
        assert np.array_equal(image, sim.image(0))  # the image from zero
        screen._SUMS.clear()
        screen._SUMS.update(cached)
    assert image[..., 1].max() > 0 and image[..., 0].max() > 0
