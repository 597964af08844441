"""Differential-drive kinematics (exact arcs) and non-penetrating contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_arena.collisions import clamp_to_arena, overlaps, resolve
from colcos_arena.kinematics import body_velocity, integrate, wrap_angle
from colcos_interfaces_py.spec import DEFAULT_SPEC

SPEC = DEFAULT_SPEC
R = SPEC.radius_m
W, H = 1.43, 0.80


# --- kinematics -----------------------------------------------------------------------------


def test_body_velocity() -> None:
    speed, rate = body_velocity(np.array([[4.0, 4.0], [2.0, 6.0], [-3.0, 3.0]]), SPEC)
    np.testing.assert_allclose(speed, [0.04, 0.04, 0.0], atol=1e-15)
    np.testing.assert_allclose(rate, [0.0, 0.04 / 0.03, 0.06 / 0.03], atol=1e-14)


@pytest.mark.parametrize("heading", [0.0, 0.3, -2.0, math.pi / 2, 3.1])
def test_straight_motion(heading: float) -> None:
    pose = np.array([0.1, 0.2, heading])
    got = integrate(pose, np.array(0.04), np.array(0.0), 0.5)
    np.testing.assert_allclose(got, [0.1 + 0.02 * math.cos(heading),
                                     0.2 + 0.02 * math.sin(heading), heading], atol=1e-15)


def test_quarter_circle_arc() -> None:
    # v = 0.1 m/s, omega = pi/2 rad/s for 1 s: a quarter circle of radius v / omega to the left.
    radius = 0.1 / (math.pi / 2)
    got = integrate(np.array([0.0, 0.0, 0.0]), np.array(0.1), np.array(math.pi / 2), 1.0)
    np.testing.assert_allclose(got, [radius, radius, math.pi / 2], atol=1e-15)
    # Facing +y and turning right about (0.5 + r, 0.5): a quarter circle, ending facing +x.
    got = integrate(np.array([0.5, 0.5, math.pi / 2]), np.array(0.1), np.array(-math.pi / 2), 1.0)
    np.testing.assert_allclose(got, [0.5 + radius, 0.5 + radius, 0.0], atol=1e-15)


@pytest.mark.parametrize("speed, rate, dt", [(0.04, 1.3, 0.2), (0.05, -2.0, 0.7),
                                             (0.01, 0.5, 3.0), (-0.03, 0.8, 0.4)])
@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_arc_motion_closed_form(speed: float, rate: float, dt: float, heading: float) -> None:
    x0, y0 = 0.6, 0.3
    got = integrate(np.array([x0, y0, heading]), np.array(speed), np.array(rate), dt)
    radius = speed / rate
    # The instantaneous centre of rotation stays put; the robot moves rate * dt around it.
    cx, cy = x0 - radius * math.sin(heading), y0 + radius * math.cos(heading)
    th = heading + rate * dt
    np.testing.assert_allclose(got[:2], [cx + radius * math.sin(th), cy - radius * math.cos(th)],
                               atol=1e-15)
    assert got[2] == pytest.approx(float(wrap_angle(np.array(th))), abs=1e-15)
    assert math.hypot(got[0] - cx, got[1] - cy) == pytest.approx(abs(radius), rel=1e-12)


def test_exact_integration_composes() -> None:
    # Ten steps of dt / 10 end where one step of dt ends (the arc is exact, not Euler).
    pose = np.array([0.4, 0.4, 0.7])
    one = integrate(pose, np.array(0.05), np.array(1.7), 1.0)
    many = pose
    for _ in range(10):
        many = integrate(many, np.array(0.05), np.array(1.7), 0.1)
    np.testing.assert_allclose(many, one, atol=1e-14)


@pytest.mark.parametrize("heading", [0.0, 2.0, -3.0])
def test_turn_in_place(heading: float) -> None:
    pose = np.array([0.3, 0.7, heading])
    got = integrate(pose, np.array(0.0), np.array(2.5), 0.4)
    assert got[0] == 0.3 and got[1] == 0.7  # exactly unmoved
    assert got[2] == pytest.approx(float(wrap_angle(np.array(heading + 1.0))), abs=1e-15)
    # From the wheels: -x, +x turns on the spot at 2 r x / L.
    speed, rate = body_velocity(np.array([-2.0, 2.0]), SPEC)
    assert float(speed) == 0.0
    assert float(rate) == pytest.approx(4.0 / 3.0, abs=1e-15)


def test_integrate_batch() -> None:
    rng = np.random.default_rng(0)
    poses = rng.random((3, 4, 3))
    speed = rng.random((3, 4)) * 0.05
    rate = np.where(rng.random((3, 4)) < 0.3, 0.0, rng.normal(0, 2, (3, 4)))
    got = integrate(poses, speed, rate, 0.2)
    assert got.shape == (3, 4, 3)
    for i in range(3):
        for j in range(4):
            np.testing.assert_array_equal(got[i, j], integrate(poses[i, j], speed[i, j],
                                                               rate[i, j], 0.2))


def test_wrap_angle_range() -> None:
    a = np.linspace(-50.0, 50.0, 10001)
    w = wrap_angle(a)
    assert np.all(w >= -math.pi) and np.all(w < math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert float(wrap_angle(np.array(math.pi))) == pytest.approx(-math.pi, abs=1e-15)
    assert float(wrap_angle(np.array(-math.pi))) == -math.pi
    assert float(wrap_angle(np.array(0.5))) == 0.5
    assert float(wrap_angle(np.array(3 * math.pi / 2))) == pytest.approx(-math.pi / 2, abs=1e-15)
    assert float(wrap_angle(np.array(-7.0))) == pytest.approx(-7.0 + 2 * math.pi, abs=1e-15)


def test_wrap_angle_just_below_minus_pi_stays_in_range() -> None:
    # Angles a hair below -pi wrap to just below +pi (or to -pi), never to +pi itself.
    a = -math.pi - np.array([4.440892098500626e-16, 1e-15, 3e-15, 1e-14])
    w = wrap_angle(a)
    assert np.all(w >= -math.pi) and np.all(w < math.pi), w.tolist()


# --- collisions -----------------------------------------------------------------------------


def _pair_distances(xy: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(xy[..., :, None, :] - xy[..., None, :, :], axis=-1)
    n = xy.shape[-2]
    return d[..., ~np.eye(n, dtype=bool)]


def _grid(n: int, width: float, height: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` non-overlapping positions in a jittered grid."""
    cols = int(width // (2 * R + 0.002))
    cells = np.array([((c + 0.5) * width / cols, (r + 0.5) * (2 * R + 0.002))
                      for r in range(int(height // (2 * R + 0.002))) for c in range(cols)])
    pick = cells[rng.permutation(len(cells))[:n]]
    return pick + rng.uniform(-0.0009, 0.0009, pick.shape)


@pytest.mark.parametrize("seed", range(8))
def test_dense_random_moves_never_overlap(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w, h, n, b = 0.40, 0.30, 40, 6  # 40 robots cover 42 % of the floor
    previous = np.stack([_grid(n, w, h, rng) for _ in range(b)])
    assert np.all(_pair_distances(previous) >= 2 * R - 1e-9)
    for _ in range(5):
        proposed = previous + rng.normal(0.0, 0.02, previous.shape)
        got = resolve(previous, proposed, R, w, h)
        assert got.shape == previous.shape
        assert np.all(_pair_distances(got) >= 2 * R - 1e-9)
        assert not overlaps(got, R).any()
        assert np.all(got[..., 0] >= R) and np.all(got[..., 0] <= w - R)
        assert np.all(got[..., 1] >= R) and np.all(got[..., 1] <= h - R)
        # A trial either resolved its contacts or kept its previous positions exactly.
        for t in range(b):
            kept = np.array_equal(got[t], previous[t])
            moved = np.all(np.linalg.norm(got[t] - proposed[t], axis=-1) < 0.2)
            assert kept or moved
        previous = got


def test_random_proposals_anywhere_never_overlap() -> None:
    rng = np.random.default_rng(99)
    previous = np.stack([_grid(25, 0.3, 0.3, rng) for _ in range(10)])
    proposed = rng.uniform(-0.05, 0.35, previous.shape)  # many overlaps, some outside
    got = resolve(previous, proposed, R, 0.3, 0.3)
    assert np.all(_pair_distances(got) >= 2 * R - 1e-9)
    assert np.all((got >= R) & (got <= 0.3 - R))


def test_robot_driven_into_another_stops_at_touching() -> None:
    previous = np.array([[[0.50, 0.4], [0.60, 0.4]]])
    proposed = np.array([[[0.57, 0.4], [0.60, 0.4]]])  # 3 cm apart: 1 cm overlap
    got = resolve(previous, proposed, R, W, H)
    d = float(np.linalg.norm(got[0, 0] - got[0, 1]))
    assert d == pytest.approx(2 * R, abs=1e-9)
    assert d >= 2 * R
    # Equal masses: both moved half the overlap along the centre line; the midpoint stays.
    np.testing.assert_allclose(got[0, :, 1], [0.4, 0.4], atol=1e-15)
    assert (got[0, 0, 0] + got[0, 1, 0]) / 2 == pytest.approx(0.585, abs=1e-15)
    assert got[0, 0, 0] == pytest.approx(0.565, abs=1e-9)


def test_robot_driven_into_one_at_the_wall_stops_at_touching() -> None:
    at_wall = W - R
    previous = np.array([[[at_wall - 0.06, 0.4], [at_wall, 0.4]]])
    proposed = np.array([[[at_wall - 0.02, 0.4], [at_wall, 0.4]]])
    got = resolve(previous, proposed, R, W, H)
    assert got[0, 1].tolist() == [at_wall, 0.4]  # the wall holds it
    assert got[0, 0, 0] == pytest.approx(at_wall - 2 * R, abs=1e-9)
    assert got[0, 0, 0] <= at_wall - 2 * R + 1e-15


def test_coincident_centres_are_separated_along_x() -> None:
    previous = np.array([[[0.3, 0.4], [0.5, 0.4]]])
    proposed = np.array([[[0.4, 0.4], [0.4, 0.4]]])
    got = resolve(previous, proposed, R, W, H)
    assert got[0, 0, 0] < got[0, 1, 0]  # lower index to the left
    np.testing.assert_allclose(got[0, :, 1], [0.4, 0.4], atol=1e-15)
    assert float(np.linalg.norm(got[0, 0] - got[0, 1])) == pytest.approx(2 * R, abs=1e-9)


def test_walls_clamp_by_the_radius() -> None:
    xy = np.array([[[-0.1, 0.5], [2.0, -1.0], [0.7, 0.4]]])
    np.testing.assert_array_equal(clamp_to_arena(xy, R, W, H),
                                  [[[R, 0.5], [W - R, R], [0.7, 0.4]]])
    got = resolve(xy, xy, R, W, H)
    np.testing.assert_array_equal(got, [[[R, 0.5], [W - R, R], [0.7, 0.4]]])


def test_fallback_keeps_previous_positions_with_no_iterations() -> None:
    previous = np.array([[[0.50, 0.4], [0.60, 0.4]], [[0.20, 0.2], [0.30, 0.2]]])
    proposed = np.array([[[0.57, 0.4], [0.60, 0.4]], [[0.21, 0.2], [0.30, 0.2]]])
    got = resolve(previous, proposed, R, W, H, iterations=0)
    np.testing.assert_array_equal(got[0], previous[0])  # overlap left: previous kept
    np.testing.assert_array_equal(got[1], proposed[1])  # no overlap: the move stands


def test_fallback_is_per_trial_when_passes_run_out() -> None:
    # A chain of three needs more than one pass; a lone pair is done in one.
    previous = np.array([[[0.40, 0.4], [0.50, 0.4], [0.60, 0.4]],
                         [[0.40, 0.4], [0.50, 0.4], [0.90, 0.4]]])
    proposed = np.array([[[0.50, 0.4], [0.53, 0.4], [0.56, 0.4]],
                         [[0.47, 0.4], [0.50, 0.4], [0.90, 0.4]]])
    got = resolve(previous, proposed, R, W, H, iterations=1)
    np.testing.assert_array_equal(got[0], previous[0])
    assert not overlaps(got, R).any()
    assert float(np.linalg.norm(got[1, 0] - got[1, 1])) == pytest.approx(2 * R, abs=1e-9)
    # With the default passes the chain resolves too, to touching neighbours.
    full = resolve(previous, proposed, R, W, H)
    assert not overlaps(full, R).any()
    assert not np.array_equal(full[0], previous[0])
    gaps = np.diff(np.sort(full[0, :, 0]))
    np.testing.assert_allclose(gaps, 2 * R, atol=1e-9)


def test_resolve_is_per_trial() -> None:
    rng = np.random.default_rng(5)
    previous = np.stack([_grid(20, 0.3, 0.25, rng) for _ in range(4)])
    proposed = previous + rng.normal(0, 0.015, previous.shape)
    batch = resolve(previous, proposed, R, 0.3, 0.25)
    for t in range(4):
        np.testing.assert_array_equal(batch[t], resolve(previous[t:t + 1], proposed[t:t + 1], R,
                                                        0.3, 0.25)[0])


def test_wheel_speeds_beyond_the_limit_run_at_the_limit() -> None:
    limit = DEFAULT_SPEC.max_wheel_speed_rad_s
    wheels = np.array([[limit + 0.5, -1e9], [3.0, -limit], [1e308, 0.0]])
    assert DEFAULT_SPEC.saturate(wheels).tolist() == [[limit, -limit], [3.0, -limit],
                                                     [limit, 0.0]]


def test_the_simulation_applies_saturated_commands() -> None:
    from colcos_arena.trial import Simulation
    from colcos_interfaces_py.world import load

    sim = Simulation(load(None, {"robots.count": 2}), [1], DEFAULT_SPEC)
    sim.apply(np.array([[[25.0, 25.0], [-3.0, 1e9]]]))
    limit = DEFAULT_SPEC.max_wheel_speed_rad_s
    assert sim.wheels.tolist() == [[[limit, limit], [-3.0, limit]]]
