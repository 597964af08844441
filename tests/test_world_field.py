"""The pheromone field: eq. 1, eq. 2 and the sum of eq. 3, against hand-written formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_interfaces_py.world import PheromoneConfig
from colcos_arena.field import field, gaussian, levels, screen_value

OFFSETS = [(0.0, 0.0), (0.01, 0.0), (0.0, -0.03), (0.04, 0.05), (-0.06, 0.06), (0.2, -0.1),
           (-0.013, -0.027)]


def eq2(dx: float, dy: float, k: float, sigma: float) -> float:
    """Eq. 2 written out: K / (2 pi sigma^2) exp(-r^2 / (2 sigma^2))."""
    return k / (2.0 * math.pi * sigma ** 2) * math.exp(-(dx * dx + dy * dy) / (2.0 * sigma ** 2))


def eq1(dx: float, dy: float, k: float, sx: float, sy: float, rho: float) -> float:
    """Eq. 1 written out: the bivariate normal density scaled by K."""
    q = dx ** 2 / sx ** 2 + dy ** 2 / sy ** 2 - 2.0 * rho * dx * dy / (sx * sy)
    return k / (2.0 * math.pi * sx * sy * math.sqrt(1.0 - rho ** 2)) * math.exp(
        -q / (2.0 * (1.0 - rho ** 2)))


@pytest.mark.parametrize("sigma, peak", [(0.06, 1.0), (0.075, 1.3), (0.05, 0.4)])
@pytest.mark.parametrize("dx, dy", OFFSETS)
def test_gaussian_is_eq2_in_closed_form(sigma: float, peak: float, dx: float, dy: float) -> None:
    spec = PheromoneConfig(sigma_x_m=sigma, sigma_y_m=sigma, peak=peak)
    got = gaussian(np.array(dx), np.array(dy), spec)
    assert float(got) == pytest.approx(eq2(dx, dy, spec.k, sigma), rel=1e-13, abs=1e-300)


def test_gaussian_eq2_known_values() -> None:
    # peak 1 at the centre; one sigma away exp(-1/2); two sigma away exp(-2).
    spec = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06, peak=1.0)
    got = gaussian(np.array([0.0, 0.06, 0.0, 0.12, 0.036]), np.array([0.0, 0.0, -0.06, 0.0, 0.048]),
                   spec)
    np.testing.assert_allclose(got, [1.0, math.exp(-0.5), math.exp(-0.5), math.exp(-2.0),
                                     math.exp(-0.5)], rtol=1e-14)


@pytest.mark.parametrize("sx, sy, rho", [(0.05, 0.08, 0.3), (0.07, 0.04, -0.6),
                                         (0.06, 0.06, 0.9), (0.03, 0.09, 0.0)])
@pytest.mark.parametrize("dx, dy", OFFSETS)
def test_gaussian_is_eq1_with_correlation(sx: float, sy: float, rho: float, dx: float,
                                          dy: float) -> None:
    spec = PheromoneConfig(sigma_x_m=sx, sigma_y_m=sy, rho=rho, peak=1.7)
    got = gaussian(np.array(dx), np.array(dy), spec)
    assert float(got) == pytest.approx(eq1(dx, dy, spec.k, sx, sy, rho), rel=1e-12, abs=1e-300)


def test_gaussian_correlation_tilts_the_field() -> None:
    # rho > 0: the field is higher along the diagonal dx = dy than along dx = -dy.
    spec = PheromoneConfig(sigma_x_m=0.05, sigma_y_m=0.05, rho=0.5)
    along = float(gaussian(np.array(0.03), np.array(0.03), spec))
    across = float(gaussian(np.array(0.03), np.array(-0.03), spec))
    assert along > across
    assert along / across == pytest.approx(math.exp(2 * 0.5 * 0.03 * 0.03 / (0.05 ** 2 * 0.75)),
                                           rel=1e-12)


def test_gaussian_grid_equals_pointwise() -> None:
    # dx [1, W] and dy [H, 1] give exactly the values of point-wise calls.
    spec = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06)
    dx = np.linspace(-0.1, 0.1, 7)
    dy = np.linspace(-0.05, 0.09, 5)
    grid = gaussian(dx[None, :], dy[:, None], spec)
    assert grid.shape == (5, 7)
    for r in range(5):
        for c in range(7):
            assert grid[r, c] == gaussian(np.array(dx[c]), np.array(dy[r]), spec)


@pytest.mark.parametrize("peak", [1.0, 1.3, 0.25, 7.0])
@pytest.mark.parametrize("sx, sy, rho", [(0.06, 0.06, 0.0), (0.05, 0.08, 0.4), (0.1, 0.02, -0.7)])
def test_k_makes_the_centre_value_the_peak(peak: float, sx: float, sy: float, rho: float) -> None:
    spec = PheromoneConfig(sigma_x_m=sx, sigma_y_m=sy, rho=rho, peak=peak)
    assert spec.k == pytest.approx(peak * 2 * math.pi * sx * sy * math.sqrt(1 - rho ** 2),
                                   rel=1e-15)
    centre = field(np.array([[0.3, 0.4]]), np.array([[0.3, 0.4]]), np.array([True]), spec)
    assert centre.shape == (1,)
    assert float(centre[0]) == pytest.approx(peak, rel=1e-14)


def test_field_sums_sources_eq3() -> None:
    spec = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06, peak=1.0, cutoff_sigmas=1e6)
    sources = np.array([[0.5, 0.3], [0.6, 0.35], [0.2, 0.7]])
    points = np.array([[0.5, 0.3], [0.55, 0.32], [0.0, 0.0], [0.25, 0.66], [1.4, 0.79]])
    got = field(points, sources, np.ones(3, dtype=bool), spec)
    assert got.shape == (5,)
    for p, (x, y) in enumerate(points):
        expected = sum(eq2(x - sx, y - sy, spec.k, 0.06) for sx, sy in sources)
        assert got[p] == pytest.approx(expected, rel=1e-13, abs=1e-300)


def test_field_drops_exactly_the_sources_beyond_the_cut_off() -> None:
    spec = PheromoneConfig(sigma_x_m=0.0625, sigma_y_m=0.0625, peak=1.0, cutoff_sigmas=4.0)
    # 4 sigma = 0.25 m (exact in binary): the point sees the sources 0.2499 m and exactly
    # 0.25 m away, not the one 0.2501 m away.
    sources = np.array([[0.25 + 0.2499, 0.25], [0.25, 0.5], [0.25 - 0.2501, 0.25]])
    got = field(np.array([[0.25, 0.25]]), sources, np.ones(3, dtype=bool), spec)
    expected = eq2(0.2499, 0.0, spec.k, 0.0625) + eq2(0.0, 0.25, spec.k, 0.0625)
    assert got[0] == pytest.approx(expected, rel=1e-13)
    assert eq2(0.2501, 0.0, spec.k, 0.0625) > 1e-4  # a term the cut-off really drops


def test_field_of_two_coincident_sources_is_twice_one() -> None:
    spec = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3)
    points = np.array([[0.4, 0.4], [0.45, 0.41]])
    one = field(points, np.array([[0.4, 0.4]]), np.array([True]), spec)
    two = field(points, np.array([[0.4, 0.4], [0.4, 0.4]]), np.array([True, True]), spec)
    np.testing.assert_array_equal(two, 2.0 * one)


def test_inactive_sources_add_exactly_zero() -> None:
    spec = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3)
    rng = np.random.default_rng(11)
    points = rng.random((40, 2))
    sources = rng.random((6, 2))
    active = np.array([True, False, True, False, False, True])
    with_inactive = field(points, sources, active, spec)
    without = field(points, sources[active], np.ones(3, dtype=bool), spec)
    np.testing.assert_array_equal(with_inactive, without)  # bit-identical
    none = field(points, sources, np.zeros(6, dtype=bool), spec)
    np.testing.assert_array_equal(none, np.zeros(40))


def test_inactive_source_sitting_on_the_point_adds_zero() -> None:
    spec = PheromoneConfig()
    got = field(np.array([[0.5, 0.5]]), np.array([[0.5, 0.5]]), np.array([False]), spec)
    assert got.tolist() == [0.0]


def test_field_batch_shape_and_independence_from_the_batch() -> None:
    spec = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06)
    rng = np.random.default_rng(3)
    b, p, s = 5, 12, 4
    points = rng.random((b, p, 2))
    sources = rng.random((b, s, 2))
    active = rng.random((b, s)) < 0.6
    batch = field(points, sources, active, spec)
    assert batch.shape == (b, p)
    for t in range(b):
        alone = field(points[t], sources[t], active[t], spec)
        assert alone.shape == (p,)
        np.testing.assert_array_equal(batch[t], alone)  # bit-identical
        single_batch = field(points[t:t + 1], sources[t:t + 1], active[t:t + 1], spec)
        np.testing.assert_array_equal(single_batch[0], alone)
    # Reordering the trials of the batch reorders the results, nothing else.
    perm = np.array([3, 0, 4, 1, 2])
    np.testing.assert_array_equal(field(points[perm], sources[perm], active[perm], spec),
                                  batch[perm])


def test_field_extra_leading_axes() -> None:
    spec = PheromoneConfig()
    rng = np.random.default_rng(5)
    points = rng.random((2, 3, 4, 2))
    sources = rng.random((2, 3, 2, 2))
    active = np.ones((2, 3, 2), dtype=bool)
    got = field(points, sources, active, spec)
    assert got.shape == (2, 3, 4)
    np.testing.assert_array_equal(got[1, 2], field(points[1, 2], sources[1, 2], active[1, 2], spec))


def test_field_rejects_bad_shapes() -> None:
    spec = PheromoneConfig()
    with pytest.raises(ValueError, match=r"must end in 2"):
        field(np.zeros((3, 3)), np.zeros((2, 2)), np.ones(2, dtype=bool), spec)
    with pytest.raises(ValueError, match=r"active \(3,\) must match sources \(2,\)"):
        field(np.zeros((3, 2)), np.zeros((2, 2)), np.ones(3, dtype=bool), spec)


def test_levels_and_screen_value() -> None:
    # eq. 8: level = 255 * field; the screen saturates at 255 and floors to an integer.
    np.testing.assert_array_equal(levels(np.array([0.0, 0.5, 1.0, 2.0])),
                                  [0.0, 127.5, 255.0, 510.0])
    shown = screen_value(np.array([-3.0, 0.0, 0.999, 127.5, 254.9999, 255.0, 300.0, 1e9]))
    assert shown.dtype == np.uint8
    assert shown.tolist() == [0, 0, 0, 127, 254, 255, 255, 255]
