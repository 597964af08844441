"""The pheromone cut-off: its radius, exactly which sources it drops, and that neither the
neighbour search's path nor the cut-off itself changes the 8-bit screen."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from colcos_arena import neighbours, placement
from colcos_interfaces_py.world import PheromoneConfig, load
from colcos_arena.field import cutoff_m, field, gaussian, in_reach, levels, screen_value
from colcos_arena.screen import static_layer
from colcos_interfaces_py.screen import pixel_centre
from paper_species import render

NO_CUTOFF = 1e6  # cutoff_sigmas far beyond any arena


def _covariance(spec: PheromoneConfig) -> np.ndarray:
    c = spec.rho * spec.sigma_x_m * spec.sigma_y_m
    return np.array([[spec.sigma_x_m ** 2, c], [c, spec.sigma_y_m ** 2]])


def _random_specs(seed: int, count: int) -> list[PheromoneConfig]:
    rng = np.random.default_rng(seed)
    specs = [PheromoneConfig(sigma_x_m=float(rng.uniform(0.001, 0.3)),
                             sigma_y_m=float(rng.uniform(0.001, 0.3)),
                             rho=float(rng.uniform(-0.99, 0.99)),
                             cutoff_sigmas=float(rng.uniform(3.0, 20.0)))
             for _ in range(count)]
    return specs + [PheromoneConfig(sigma_x_m=0.02, sigma_y_m=0.2, rho=0.0),
                    PheromoneConfig(sigma_x_m=0.2, sigma_y_m=0.02, rho=-0.9),
                    PheromoneConfig(sigma_x_m=0.1, sigma_y_m=0.1, rho=0.95)]


@pytest.mark.parametrize("spec", _random_specs(4, 40), ids=lambda s: f"{s.sigma_x_m:.3f}"
                         f"-{s.sigma_y_m:.3f}-{s.rho:+.2f}")
def test_cutoff_is_the_widest_axis_of_the_covariance(spec: PheromoneConfig) -> None:
    widest = float(np.linalg.eigvalsh(_covariance(spec))[-1])
    assert cutoff_m(spec) == pytest.approx(spec.cutoff_sigmas * math.sqrt(widest), rel=1e-12)
    # Every point at the cut-off radius is at least cutoff_sigmas Mahalanobis units out,
    # and along the widest axis exactly that many.
    inverse = np.linalg.inv(_covariance(spec))
    angle = np.linspace(0.0, 2.0 * np.pi, 721)
    ring = cutoff_m(spec) * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    mahalanobis = np.sqrt(np.einsum("ni,ij,nj->n", ring, inverse, ring))
    assert mahalanobis.min() >= spec.cutoff_sigmas * (1.0 - 1e-9)
    axis = np.linalg.eigh(_covariance(spec))[1][:, -1] * cutoff_m(spec)
    assert math.sqrt(axis @ inverse @ axis) == pytest.approx(spec.cutoff_sigmas, rel=1e-9)


def test_cutoff_of_the_defaults() -> None:
    assert cutoff_m(PheromoneConfig()) == 8.0 * 0.06
    assert cutoff_m(PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075)) == 8.0 * 0.075
    assert cutoff_m(PheromoneConfig(sigma_x_m=0.0625, sigma_y_m=0.03, cutoff_sigmas=4.0)) == 0.25
    # With rho != 0 the widest axis is wider than both sigmas.
    tilted = PheromoneConfig(sigma_x_m=0.05, sigma_y_m=0.05, rho=0.6, cutoff_sigmas=4.0)
    assert cutoff_m(tilted) == pytest.approx(4.0 * 0.05 * math.sqrt(1.6), rel=1e-15)


def test_in_reach_is_inclusive_at_the_radius() -> None:
    spec = PheromoneConfig(sigma_x_m=0.0625, sigma_y_m=0.0625, cutoff_sigmas=8.0)  # 0.5 m
    d2 = np.array([0.0, 0.25 - 2.0 ** -40, 0.25, 0.25 + 2.0 ** -40])
    assert in_reach(d2, spec).tolist() == [True, True, True, False]


def test_a_source_exactly_at_the_cut_off_counts_and_one_beyond_adds_exactly_zero() -> None:
    spec = PheromoneConfig(sigma_x_m=0.0625, sigma_y_m=0.0625, cutoff_sigmas=8.0)  # 0.5 m
    point = np.array([[0.25, 0.25]])
    at = field(point, np.array([[0.75, 0.25]]), np.array([True]), spec)
    expected = gaussian(np.array([-0.5]), np.array([0.0]), spec)
    assert expected[0] > 0.0
    np.testing.assert_array_equal(at, expected)
    beyond = field(point, np.array([[0.75 + 2.0 ** -40, 0.25]]), np.array([True]), spec)
    assert beyond.tolist() == [0.0]


@pytest.mark.parametrize("spec", [
    PheromoneConfig(sigma_x_m=0.0625, sigma_y_m=0.0625, cutoff_sigmas=4.0),
    PheromoneConfig(sigma_x_m=0.05, sigma_y_m=0.08, rho=0.7, cutoff_sigmas=3.0),
    PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3),
], ids=["round", "tilted", "repellent"])
def test_field_drops_exactly_the_sources_beyond_the_cut_off(spec: PheromoneConfig) -> None:
    rng = np.random.default_rng(17)
    reach = cutoff_m(spec)
    points = rng.uniform(0.0, 1.0, size=(25, 2))
    # Sources round each point at distances straddling the cut-off, and some anywhere.
    angle = rng.uniform(-np.pi, np.pi, size=(25, 6))
    radius = reach * np.array([0.3, 1.0 - 1e-9, 1.0 - 1e-15, 1.0 + 1e-15, 1.0 + 1e-9, 1.7])
    near = points[:, None, :] + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    sources = np.concatenate([near.reshape(-1, 2), rng.uniform(-0.5, 1.5, size=(40, 2))])
    active = rng.random(sources.shape[0]) < 0.9
    no_cut = dataclasses.replace(spec, cutoff_sigmas=NO_CUTOFF)
    dropped = 0
    for p in range(points.shape[0]):
        d = points[p] - sources
        kept = active & ((d * d).sum(axis=-1) <= reach * reach)
        dropped += int(np.count_nonzero(active & ~kept))
        got = field(points[p:p + 1], sources, active, spec)
        # The same terms, added in the same order, with nothing cut off at all.
        want = field(points[p:p + 1], sources[kept], np.ones(int(kept.sum()), bool), no_cut)
        np.testing.assert_array_equal(got, want)
    assert dropped > 25 * 2


def _spy_paths(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """Record, for each neighbour search, whether it went through the cells."""
    used: list[bool] = []
    original: Callable[..., neighbours.Pairs] = neighbours.within

    def spy(*args: object, **kwargs: object) -> neighbours.Pairs:
        pairs = original(*args, **kwargs)
        used.append(pairs.keep is None)
        return pairs

    monkeypatch.setattr(neighbours, "within", spy)
    return used


@pytest.mark.parametrize("fraction_active", [1.0, 0.7, 0.3])
def test_field_by_cells_equals_field_by_all_pairs(monkeypatch: pytest.MonkeyPatch,
                                                  fraction_active: float) -> None:
    rng = np.random.default_rng(23)
    spec = PheromoneConfig(sigma_x_m=0.03, sigma_y_m=0.045, rho=0.3, peak=1.3,
                           cutoff_sigmas=5.0)
    b, p, s = 3, 160, 700
    points = rng.uniform(0.0, [1.43, 0.8], size=(b, p, 2))
    sources = rng.uniform(0.0, [1.43, 0.8], size=(b, s, 2))
    active = rng.random((b, s)) < fraction_active
    used = _spy_paths(monkeypatch)
    monkeypatch.setattr(neighbours, "CELLS_ABOVE", 0)
    by_cells = field(points, sources, active, spec)
    monkeypatch.setattr(neighbours, "CELLS_ABOVE", 10 ** 12)
    by_pairs = field(points, sources, active, spec)
    sparse = 2 * active.sum() < active.size
    assert used == [True, sparse]
    np.testing.assert_array_equal(by_cells, by_pairs)
    assert np.count_nonzero(by_cells) > b * p // 2
    # And both are the plain sum over the sources in index order.
    reach = cutoff_m(spec)
    total = np.zeros((b, p))
    for j in range(s):
        dx = points[..., 0] - sources[:, j, None, 0]
        dy = points[..., 1] - sources[:, j, None, 1]
        ok = active[:, j, None] & (dx * dx + dy * dy <= reach * reach)
        total = total + np.where(ok, gaussian(dx, dy, spec), 0.0)
    np.testing.assert_array_equal(by_cells, total)


@pytest.fixture(scope="module")
def paper_screen() -> dict[str, np.ndarray]:
    cfg = load(None)
    goals = placement.goal_positions(cfg)
    releases = np.array([goals[0] + [0.012, -0.02], goals[4], [0.05, 0.75], [1.4, 0.02],
                         [0.7, 0.4]])
    active = np.array([True, True, True, True, False])
    images = {}
    for name, factor in (("cut", None), ("no_cut", NO_CUTOFF)):
        att, rep = cfg.attractive, cfg.repellent
        if factor is not None:
            att = dataclasses.replace(att, cutoff_sigmas=factor)
            rep = dataclasses.replace(rep, cutoff_sigmas=factor)
        images[name] = render(goals, releases, active, att, rep, cfg.arena)
        images[name + "_static"] = static_layer(goals, att, cfg.arena)
    images["goals"], images["releases"], images["active"] = goals, releases, active
    return images


def test_the_cut_off_leaves_the_paper_screen_unchanged(
        paper_screen: dict[str, np.ndarray]) -> None:
    cut, no_cut = paper_screen["cut"], paper_screen["no_cut"]
    assert cut.shape == (1080, 1920, 3) and cut.dtype == np.uint8
    np.testing.assert_array_equal(cut, no_cut)
    assert cut[..., 2].max() == 255 and cut[..., 0].max() == 255  # both pheromones drawn
    assert np.count_nonzero(cut[..., 0]) > 10000 and not cut[..., 1].any()


def test_static_layer_is_the_blue_channel(paper_screen: dict[str, np.ndarray]) -> None:
    np.testing.assert_array_equal(paper_screen["cut_static"], paper_screen["cut"][..., 2])
    np.testing.assert_array_equal(paper_screen["no_cut_static"], paper_screen["no_cut"][..., 2])
    assert not paper_screen["cut_static"].flags.writeable  # shared by every trial: read-only


def test_rendered_pixels_equal_the_field_at_pixel_centres(
        paper_screen: dict[str, np.ndarray]) -> None:
    cfg = load(None)
    rng = np.random.default_rng(29)
    rows = rng.integers(0, cfg.arena.pixels_y, size=20000)
    cols = rng.integers(0, cfg.arena.pixels_x, size=20000)
    centres = pixel_centre(rows, cols, cfg.arena)
    goals, releases, active = (paper_screen[k] for k in ("goals", "releases", "active"))
    blue = screen_value(levels(field(centres, goals, np.ones(len(goals), bool),
                                     cfg.attractive)))
    red = screen_value(levels(field(centres, releases, active, cfg.repellent)))
    image = paper_screen["cut"]
    np.testing.assert_array_equal(image[rows, cols, 2], blue)
    np.testing.assert_array_equal(image[rows, cols, 0], red)
    assert np.count_nonzero(blue) > 1000 and np.count_nonzero(red) > 1000
