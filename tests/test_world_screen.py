"""The screen: pixel geometry, the rendered image (eq. 8 with the text's colours) and
colour sensors in screen mode reading exactly the rendered pixel under them."""

from __future__ import annotations

import numpy as np
import pytest

from colcos_interfaces_py.world import ArenaConfig, PheromoneConfig, Sensing, load
from colcos_arena.field import field, levels, screen_value
from colcos_interfaces_py.screen import pixel_centre, pixel_of
from colcos_arena.sensors import sensor_points
from colcos_arena.placement import goal_positions
from colcos_interfaces_py.spec import BLUE, DEFAULT_SPEC, GREEN, RED
from paper_species import colour_levels, render

ARENA = ArenaConfig()  # 1.43 x 0.80 m, 1920 x 1080 px
SMALL = ArenaConfig(width_m=0.48, height_m=0.32, pixels_x=240, pixels_y=160)  # 2 mm pixels
ATTRACTIVE = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06, peak=1.0)
REPELLENT = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3)


def test_pixel_size_of_the_default_screen() -> None:
    assert ARENA.width_m / ARENA.pixels_x == pytest.approx(0.745e-3, rel=1e-3)
    assert ARENA.height_m / ARENA.pixels_y == pytest.approx(0.7407e-3, rel=1e-3)


@pytest.mark.parametrize("arena", [ARENA, SMALL])
def test_pixel_centre_round_trip(arena: ArenaConfig) -> None:
    rows = np.arange(arena.pixels_y)
    cols = np.arange(arena.pixels_x)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    centres = pixel_centre(rr, cc, arena)
    assert centres.shape == (arena.pixels_y, arena.pixels_x, 2)
    back_r, back_c = pixel_of(centres, arena)
    np.testing.assert_array_equal(back_r, rr)
    np.testing.assert_array_equal(back_c, cc)


@pytest.mark.parametrize("arena", [ARENA, SMALL])
def test_pixel_of_points_lies_within_half_a_pixel(arena: ArenaConfig) -> None:
    rng = np.random.default_rng(7)
    points = rng.random((500, 2)) * [arena.width_m, arena.height_m]
    snapped = pixel_centre(*pixel_of(points, arena), arena)  # where a sensor reads
    px = arena.width_m / arena.pixels_x
    py = arena.height_m / arena.pixels_y
    assert np.all(np.abs(snapped[:, 0] - points[:, 0]) <= px / 2 + 1e-12)
    assert np.all(np.abs(snapped[:, 1] - points[:, 1]) <= py / 2 + 1e-12)


def test_row_zero_is_the_top_edge() -> None:
    py = SMALL.height_m / SMALL.pixels_y
    px = SMALL.width_m / SMALL.pixels_x
    top = pixel_of(np.array([0.1, SMALL.height_m - 1e-6]), SMALL)
    bottom = pixel_of(np.array([0.1, 1e-6]), SMALL)
    assert (int(top[0]), int(bottom[0])) == (0, SMALL.pixels_y - 1)
    np.testing.assert_allclose(pixel_centre(np.array(0), np.array(0), SMALL),
                               [px / 2, SMALL.height_m - py / 2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        pixel_centre(np.array(SMALL.pixels_y - 1), np.array(SMALL.pixels_x - 1), SMALL),
        [SMALL.width_m - px / 2, py / 2], rtol=0, atol=1e-15)
    # Column grows with x, row grows as y falls.
    r, c = pixel_of(np.array([[0.011, 0.3], [0.011, 0.1], [0.3, 0.1]]), SMALL)
    assert c.tolist() == [5, 5, 150]
    assert r.tolist() == [10, 110, 110]


def test_pixel_of_clips_points_outside_the_screen() -> None:
    r, c = pixel_of(np.array([[-0.1, 5.0], [SMALL.width_m, 0.0], [9.0, -1.0]]), SMALL)
    assert r.tolist() == [0, SMALL.pixels_y - 1, SMALL.pixels_y - 1]
    assert c.tolist() == [0, SMALL.pixels_x - 1, SMALL.pixels_x - 1]


def _image(attractive: np.ndarray, repellent: np.ndarray, active: np.ndarray,
           arena: ArenaConfig = SMALL, rep_spec: PheromoneConfig = REPELLENT) -> np.ndarray:
    return render(attractive, repellent, active, ATTRACTIVE, rep_spec, arena)


def test_render_puts_attractive_in_blue_and_repellent_in_red() -> None:
    # A source on a pixel centre: that pixel shows the full level (peak 1 -> 255).
    attractive = pixel_centre(np.array([[40]]), np.array([[60]]), SMALL)[0]
    repellent = pixel_centre(np.array([[120]]), np.array([[180]]), SMALL)[0]
    image = _image(attractive, repellent, np.array([True]))
    assert image.shape == (SMALL.pixels_y, SMALL.pixels_x, 3)
    assert image.dtype == np.uint8
    assert image[40, 60].tolist() == [0, 0, 255]
    assert image[120, 180, RED] == 255  # peak 1.3 saturates
    assert image[120, 180, BLUE] == 0  # far (> 10 sigma) from the attractive source
    assert not image[..., GREEN].any()
    # Each channel is brightest at its own source.
    assert np.unravel_index(np.argmax(image[..., BLUE]), image.shape[:2]) == (40, 60)
    red = image[..., RED].astype(int)
    assert red[120, 180] == red.max()


def test_render_without_releases_has_an_empty_red_channel() -> None:
    goals = np.array([[0.2, 0.15], [0.3, 0.15]])
    image = _image(goals, np.array([[0.2, 0.15], [0.3, 0.15]]), np.array([False, False]))
    assert not image[..., RED].any()
    assert image[..., BLUE].max() > 0
    # Repellent disabled: no red even where sources are marked active.
    disabled = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3, enabled=False)
    image = _image(goals, goals, np.array([True, True]), rep_spec=disabled)
    assert not image[..., RED].any()


def test_render_saturates_where_peaks_overlap() -> None:
    # Two sources 2 cm apart: between them the level is ~2 * 255 * exp(-1/72) > 255.
    sources = np.array([[0.2, 0.16], [0.22, 0.16]])
    image = _image(sources, sources, np.array([False, False]))
    r, c = pixel_of(np.array([0.21, 0.16]), SMALL)
    raw = levels(field(pixel_centre(r, c, SMALL)[None], sources, np.ones(2, dtype=bool),
                       ATTRACTIVE))[0]
    assert raw > 500.0
    assert image[r, c, BLUE] == 255
    # The whole saturated region is exactly where the raw level reaches 255.
    rows, cols = np.meshgrid(np.arange(SMALL.pixels_y), np.arange(SMALL.pixels_x), indexing="ij")
    all_levels = levels(field(pixel_centre(rows, cols, SMALL).reshape(-1, 2), sources,
                              np.ones(2, dtype=bool), ATTRACTIVE)).reshape(rows.shape)
    np.testing.assert_array_equal(image[..., BLUE] == 255, all_levels >= 255.0)


@pytest.mark.parametrize("arena", [ARENA, SMALL])
def test_render_equals_screen_value_of_the_field_at_pixel_centres(arena: ArenaConfig) -> None:
    rng = np.random.default_rng(21)
    extent = np.array([arena.width_m, arena.height_m])
    attractive = rng.random((4, 2)) * extent
    repellent = rng.random((5, 2)) * extent
    active = np.array([True, False, True, True, False])
    image = render(attractive, repellent, active, ATTRACTIVE, REPELLENT, arena)
    rows = rng.integers(0, arena.pixels_y, 3000)
    cols = rng.integers(0, arena.pixels_x, 3000)
    # Pixels near each source too, where the values are large and saturate.
    near_r, near_c = pixel_of(np.concatenate([attractive, repellent])[:, None, :]
                              + rng.normal(0.0, 0.02, (9, 50, 2)), arena)
    rows = np.concatenate([rows, near_r.ravel()])
    cols = np.concatenate([cols, near_c.ravel()])
    centres = pixel_centre(rows, cols, arena)
    blue = screen_value(levels(field(centres, attractive, np.ones(4, dtype=bool), ATTRACTIVE)))
    red = screen_value(levels(field(centres, repellent, active, REPELLENT)))
    np.testing.assert_array_equal(image[rows, cols, BLUE], blue)
    np.testing.assert_array_equal(image[rows, cols, RED], red)
    np.testing.assert_array_equal(image[rows, cols, GREEN], 0)
    assert (red == 255).any() and (blue > 200).any()


def test_default_world_image_has_a_blue_spot_per_goal() -> None:
    cfg = load(None)
    goals = goal_positions(cfg)
    image = render(goals, np.zeros_like(goals), np.zeros(len(goals), dtype=bool),
                   cfg.attractive, cfg.repellent, cfg.arena)
    r, c = pixel_of(goals, cfg.arena)
    # peak 1.0 and the goals are at most half a pixel off a pixel centre: 254 or 255.
    assert np.all(image[r, c, BLUE] >= 254)
    assert not image[..., RED].any()
    assert image[0, 0, BLUE] == 0


@pytest.mark.parametrize("arena", [ARENA, SMALL])
def test_screen_sensors_read_the_image_pixel_under_them(arena: ArenaConfig) -> None:
    rng = np.random.default_rng(4)
    extent = np.array([arena.width_m, arena.height_m])
    b, n = 3, 5
    attractive = rng.random((b, 3, 2)) * extent
    repellent = rng.random((b, n, 2)) * extent
    active = rng.random((b, n)) < 0.7
    # Robots close to the sources, so the readings are neither all 0 nor all saturated.
    xy = np.concatenate([attractive, repellent[:, :2]], axis=1) + rng.normal(0, 0.04, (b, n, 2))
    poses = np.concatenate([np.clip(xy, 0.03, extent - 0.03),
                            rng.uniform(-np.pi, np.pi, (b, n, 1))], axis=-1)
    points = sensor_points(poses, DEFAULT_SPEC)
    got = colour_levels(points, attractive, repellent, active, ATTRACTIVE, REPELLENT, arena,
                        Sensing.SCREEN, DEFAULT_SPEC)
    assert got.shape == (b, n, 4, 3)
    for t in range(b):
        image = render(attractive[t], repellent[t], active[t], ATTRACTIVE, REPELLENT, arena)
        r, c = pixel_of(points[t], arena)
        np.testing.assert_array_equal(got[t], image[r, c].astype(np.float64))
    assert got[..., BLUE].max() > 100
