"""Simulated sensors: colour-sensor geometry, ADC counts and the front proximity beams."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_interfaces_py.world import ArenaConfig, PheromoneConfig, Sensing
from colcos_arena.field import field, levels
from colcos_arena.sensors import counts, proximity, sensor_points
from colcos_robot.controller import perceive
from colcos_interfaces_py.spec import ADC_MAX, BLUE, CLEAR, DEFAULT_SPEC, GREEN, RED, RobotSpec
from paper_species import colour_levels

ARENA = ArenaConfig()  # 1.43 x 0.80 m
SPEC = DEFAULT_SPEC
R = SPEC.radius_m
LEFT, CENTRE, RIGHT = 2, 1, 0  # beam indices of (-40 deg, 0, +40 deg): + is to the left


def test_sensor_points_at_heading_zero() -> None:
    got = sensor_points(np.array([0.5, 0.4, 0.0]), SPEC)
    np.testing.assert_allclose(got, [[0.5, 0.415], [0.515, 0.4], [0.5, 0.385], [0.485, 0.4]],
                               rtol=0, atol=1e-15)


def test_sensor_points_at_heading_quarter_turn() -> None:
    # Facing +y: the robot's Y+ (left) is world -x, its X+ (front) is world +y.
    got = sensor_points(np.array([0.5, 0.4, math.pi / 2]), SPEC)
    np.testing.assert_allclose(got, [[0.485, 0.4], [0.5, 0.415], [0.515, 0.4], [0.5, 0.385]],
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize("heading", [0.0, 0.3, -1.2, math.pi / 2, 2.8, -math.pi, 3.0])
def test_sensor_points_order_and_offset(heading: float) -> None:
    pose = np.array([0.7, 0.3, heading])
    got = sensor_points(pose, SPEC)
    assert got.shape == (4, 2)
    fwd = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-math.sin(heading), math.cos(heading)])
    expected = pose[:2] + 0.015 * np.array([left, fwd, -left, -fwd])  # Y+, X+, Y-, X-
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(got - pose[:2], axis=-1), 0.015, rtol=1e-12)
    # Opposite sensors are 3 cm apart.
    assert np.linalg.norm(got[0] - got[2]) == pytest.approx(0.03, rel=1e-12)
    assert np.linalg.norm(got[1] - got[3]) == pytest.approx(0.03, rel=1e-12)


def test_sensor_points_batch_shape() -> None:
    rng = np.random.default_rng(1)
    poses = rng.random((3, 5, 3))
    got = sensor_points(poses, SPEC)
    assert got.shape == (3, 5, 4, 2)
    np.testing.assert_array_equal(got[2, 4], sensor_points(poses[2, 4], SPEC))


def test_counts_and_levels_round_trip() -> None:
    # Levels on the ADC's grid (multiples of 1/128) come back exactly.
    rng = np.random.default_rng(2)
    lv = rng.integers(0, 255 * 128 + 1, (2, 3, 4, 3)) / 128.0
    raw = counts(lv, SPEC)
    assert raw.shape == (2, 3, 4, 4)
    assert raw.dtype == np.uint16
    np.testing.assert_array_equal(perceive(raw, SPEC), lv)
    np.testing.assert_array_equal(raw[..., CLEAR],
                                  np.minimum(raw[..., :3].astype(int).sum(axis=-1), ADC_MAX))


def test_counts_known_values_and_saturation() -> None:
    lv = np.array([[255.0, 0.0, 255.0], [1.0, 2.0, 3.0], [0.004, 0.0, 0.5], [600.0, 0.0, -1.0]])
    raw = counts(lv, SPEC)
    assert raw.tolist() == [[32640, 0, 32640, 65280], [128, 256, 384, 768], [1, 0, 64, 65],
                            [65535, 0, 0, 65535]]
    assert perceive(raw, SPEC).tolist() == [[255.0, 0.0, 255.0], [1.0, 2.0, 3.0],
                                                    [1 / 128, 0.0, 0.5],
                                                    [SPEC.max_level, 0.0, 0.0]]
    # Three full channels exceed the 16-bit clear channel: it saturates.
    assert counts(np.full((4, 3), 255.0), SPEC)[0].tolist() == [32640, 32640, 32640, 65535]


def test_analytic_colour_levels_are_the_raw_field() -> None:
    att = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06)
    rep = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, peak=1.3)
    goals = np.array([[[0.5, 0.4], [0.72, 0.4]]])
    releases = np.array([[[0.51, 0.41], [0.0, 0.0]]])
    active = np.array([[True, False]])
    poses = np.array([[[0.5, 0.4, 0.3], [0.6, 0.42, -2.0]]])
    points = sensor_points(poses, SPEC)
    got = colour_levels(points, goals, releases, active, att, rep, ARENA, Sensing.ANALYTIC, SPEC)
    blue = levels(field(points.reshape(1, 8, 2), goals, np.ones((1, 2), dtype=bool), att))
    red = levels(field(points.reshape(1, 8, 2), releases, active, rep))
    np.testing.assert_array_equal(got[..., BLUE], blue.reshape(1, 2, 4))
    np.testing.assert_array_equal(got[..., RED], red.reshape(1, 2, 4))
    np.testing.assert_array_equal(got[..., GREEN], 0.0)
    # Not quantised: the readings are not whole levels.
    assert not np.all(got[..., BLUE] == np.floor(got[..., BLUE]))


def test_analytic_colour_levels_clip_at_the_adc_range() -> None:
    att = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06, peak=5.0)  # 1275 levels at the centre
    rep = PheromoneConfig(sigma_x_m=0.075, sigma_y_m=0.075, enabled=False)
    goals = np.array([[[0.5, 0.4]]])
    points = np.full((1, 1, 4, 2), 0.0) + [0.5, 0.4]
    got = colour_levels(points, goals, goals, np.array([[True]]), att, rep, ARENA,
                        Sensing.ANALYTIC, SPEC)
    np.testing.assert_array_equal(got[..., BLUE], SPEC.max_level)  # 65535 / 128
    np.testing.assert_array_equal(got[..., RED], 0.0)  # repellent disabled


def _pair(gap: float, bearing: float = 0.0, heading: float = 0.0) -> np.ndarray:
    """Robot 0 at the arena centre facing ``heading``; robot 1 ``gap`` away (edge to edge) in
    the direction ``heading + bearing``."""
    centre = np.array([0.7, 0.4])
    d = 2 * R + gap
    other = centre + d * np.array([math.cos(heading + bearing), math.sin(heading + bearing)])
    return np.array([[[*centre, heading], [*other, heading + 1.0]]])


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5, math.pi / 2])
@pytest.mark.parametrize("gap", [0.0, 0.01, 0.025, 0.05])
def test_robot_straight_ahead_is_seen_on_the_centre_beam(heading: float, gap: float) -> None:
    ranges = proximity(_pair(gap, 0.0, heading), SPEC, ARENA)
    assert ranges.shape == (1, 2, 3)
    assert ranges[0, 0, CENTRE] == pytest.approx(gap, abs=1e-12)
    assert ranges[0, 0, LEFT] == math.inf
    assert ranges[0, 0, RIGHT] == math.inf


@pytest.mark.parametrize("bearing, beam", [(math.radians(40), LEFT), (math.radians(-40), RIGHT),
                                           (math.radians(55), LEFT), (math.radians(-25), RIGHT)])
def test_robot_to_the_side_is_seen_on_that_beam_only(bearing: float, beam: int) -> None:
    ranges = proximity(_pair(0.02, bearing, 0.4), SPEC, ARENA)[0, 0]
    assert ranges[beam] == pytest.approx(0.02, abs=1e-12)
    assert [i for i in range(3) if ranges[i] < math.inf] == [beam]


def test_robot_between_two_cones_is_seen_by_both() -> None:
    # At +20 deg the robot sits on the edge of the centre and of the left cone.
    ranges = proximity(_pair(0.03, math.radians(19.999), 0.0), SPEC, ARENA)[0, 0]
    assert ranges[CENTRE] == pytest.approx(0.03, abs=1e-12)
    assert ranges[LEFT] == math.inf
    ranges = proximity(_pair(0.03, math.radians(25.0), 0.0), SPEC, ARENA)[0, 0]
    assert ranges[LEFT] == pytest.approx(0.03, abs=1e-12)
    assert ranges[CENTRE] == math.inf


@pytest.mark.parametrize("gap", [0.0500001, 0.06, 0.2])
def test_robot_beyond_range_reads_inf(gap: float) -> None:
    ranges = proximity(_pair(gap), SPEC, ARENA)
    np.testing.assert_array_equal(ranges, math.inf)


def test_robot_behind_is_not_seen() -> None:
    ranges = proximity(_pair(0.005, math.pi), SPEC, ARENA)
    np.testing.assert_array_equal(ranges[0, 0], math.inf)
    # Robot 1 faces 1 rad (57 deg) left of the line to robot 0: it sees robot 0 at -57 deg,
    # inside its right cone (-40 +- 20 deg).
    assert ranges[0, 1, RIGHT] == pytest.approx(0.005, abs=1e-12)
    assert ranges[0, 1, CENTRE] == ranges[0, 1, LEFT] == math.inf


def test_the_nearest_of_two_robots_in_a_cone_is_reported() -> None:
    centre = np.array([0.7, 0.4])
    poses = np.array([[[*centre, 0.0], [centre[0] + 2 * R + 0.04, 0.4, 0.0],
                       [centre[0] + 2 * R + 0.015, 0.405, 0.0]]])
    ranges = proximity(poses, SPEC, ARENA)
    expected = math.hypot(2 * R + 0.015, 0.005) - 2 * R
    assert ranges[0, 0, CENTRE] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("heading, xy, dist", [
    (0.0, (1.43 - 0.05, 0.4), 0.05),  # facing the x = W wall
    (math.pi, (0.06, 0.4), 0.06),  # facing the x = 0 wall
    (math.pi / 2, (0.7, 0.8 - 0.045), 0.045),  # facing y = H
    (-math.pi / 2, (0.7, 0.035), 0.035),  # facing y = 0
])
def test_wall_ahead_gives_distance_minus_radius(heading: float, xy: tuple[float, float],
                                                dist: float) -> None:
    ranges = proximity(np.array([[[*xy, heading]]]), SPEC, ARENA)[0, 0]
    assert ranges[CENTRE] == pytest.approx(dist - R, abs=1e-12)
    # The side cones (40 +- 20 deg) meet the wall along their inner edge, 20 deg off normal.
    side = dist / math.cos(math.radians(20.0)) - R
    expected_side = side if side <= SPEC.proximity_range_m else math.inf
    assert ranges[LEFT] == pytest.approx(expected_side, abs=1e-12)
    assert ranges[RIGHT] == pytest.approx(expected_side, abs=1e-12)


def test_wall_at_an_angle_and_touching() -> None:
    # Facing 30 deg left of the x = W wall's normal: the centre cone's right edge (10 deg off
    # the normal) is the nearest ray; the right cone (-40 +- 20 deg) contains the normal.
    ranges = proximity(np.array([[[1.43 - 0.04, 0.4, math.radians(30.0)]]]), SPEC, ARENA)[0, 0]
    assert ranges[CENTRE] == pytest.approx(0.04 / math.cos(math.radians(10.0)) - R, abs=1e-12)
    assert ranges[RIGHT] == pytest.approx(0.04 - R, abs=1e-12)
    assert ranges[LEFT] == pytest.approx(0.04 / math.cos(math.radians(50.0)) - R, abs=1e-12)
    touching = proximity(np.array([[[1.43 - R, 0.4, 0.0]]]), SPEC, ARENA)[0, 0]
    assert touching[CENTRE] == pytest.approx(0.0, abs=1e-12)


def test_wall_behind_is_not_seen() -> None:
    ranges = proximity(np.array([[[1.43 - 0.025, 0.4, math.pi]]]), SPEC, ARENA)
    np.testing.assert_array_equal(ranges, math.inf)


def test_proximity_range_setting_applies() -> None:
    spec = RobotSpec(proximity_range_m=0.1)
    ranges = proximity(_pair(0.08), spec, ARENA)
    assert ranges[0, 0, CENTRE] == pytest.approx(0.08, abs=1e-12)


def test_proximity_batch_is_per_trial() -> None:
    poses = np.concatenate([_pair(0.01), _pair(0.03, math.radians(40)), _pair(0.2)])
    batch = proximity(poses, SPEC, ARENA)
    assert batch.shape == (3, 2, 3)
    for t in range(3):
        np.testing.assert_array_equal(batch[t], proximity(poses[t:t + 1], SPEC, ARENA)[0])
