"""The repellent layer's sum is reused across renders when a release only adds sources
after the last render's, and the image is exactly the image rendered from zero."""

from __future__ import annotations

import numpy as np
import pytest

from colcos_arena import screen
from colcos_arena.config import ArenaConfig, PheromoneConfig
from colcos_arena.screen import render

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


def test_a_later_release_extends_the_last_sum_in_place_and_an_earlier_one_starts_over():
    sources = np.array([[0.1, 0.1], [0.2, 0.1], [0.3, 0.2], [0.4, 0.3]])
    screen._SUMS.clear()
    _render(sources, np.array([True, True, False, False]), SMALL)
    (indices, _, total), = screen._SUMS.values()
    assert indices.tolist() == [0, 1]
    _render(sources, np.array([True, True, False, True]), SMALL)
    (indices, _, extended), = screen._SUMS.values()
    assert indices.tolist() == [0, 1, 3] and extended is total  # only source 3 was added
    _render(sources, np.array([True, True, True, True]), SMALL)  # 2 < 3: summed from zero
    (indices, _, fresh), = screen._SUMS.values()
    assert indices.tolist() == [0, 1, 2, 3] and fresh is not total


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
