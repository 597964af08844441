"""The robot controller: eq. 4-7 (atan2, erratum 2 sign), eq. 9-10 and the FSM of Fig. 3."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_interfaces_py.world import PheromoneConfig
from colcos_arena.field import field, levels
from colcos_arena.kinematics import body_velocity, wrap_angle
from colcos_arena.sensors import sensor_points
from colcos_interfaces_py.spec import BLUE, DEFAULT_SPEC, GREEN, RED
from colcos_interfaces_py.controller_params import Channel, ControllerParams
from colcos_interfaces_py.seeding import robot_rng
from colcos_robot.controller import (
    UNIFORMS_PER_STEP,
    Memory,
    after_release,
    draw_uniforms,
    perceive,
    State,
    fused_heading,
    steer,
    step,
    unit_gradient,
)

SPEC = DEFAULT_SPEC
PARAMS = ControllerParams()
DT = 0.2
BEAMS = np.array(SPEC.proximity_angles_rad)  # (-40 deg, 0, +40 deg)
CLEAR = np.full(3, np.inf)
NO_DRAW = np.array([0.99, 0.5, 0.5, 0.5])  # no wander turn this step (0.99 > p_turn)
V_WHEEL = PARAMS.base_speed_m_s / SPEC.wheel_radius_m  # 4 rad/s: straight on at v_b
GAUSS = PheromoneConfig(sigma_x_m=0.06, sigma_y_m=0.06)


def _sensed(source: np.ndarray, pose: np.ndarray, spec: PheromoneConfig = GAUSS) -> np.ndarray:
    """Raw field (0-255 levels) under the four sensors of ``pose`` from one source."""
    points = sensor_points(pose, SPEC)
    return levels(field(points, source[None, :], np.array([True]), spec))


def _exact_uphill(bearing: float, distance: float, sigma: float) -> float:
    """What eq. 6 (atan2, fixed sign) gives for one isotropic Gaussian source.

    Sensors at +-a on the robot's axes: P0 - P2 and P1 - P3 are proportional to
    sinh(a d sin(b) / sigma^2) and sinh(a d cos(b) / sigma^2).
    """
    k = SPEC.sensor_offset_m * distance / sigma ** 2
    return math.atan2(math.sinh(k * math.sin(bearing)), math.sinh(k * math.cos(bearing)))


def uphill_angle(values: np.ndarray) -> np.ndarray:
    """Uphill direction in the robot frame (eq. 6 with atan2): the controller's gradient."""
    gx, gy = unit_gradient(values)
    return np.arctan2(gy, gx)


def _levels(blue: list[float] | None = None, red: list[float] | None = None) -> np.ndarray:
    out = np.zeros((4, 3))
    if blue is not None:
        out[:, BLUE] = blue
    if red is not None:
        out[:, RED] = red
    return out


def _step(state: Memory, lv: np.ndarray, ranges: np.ndarray = CLEAR,
          u: np.ndarray = NO_DRAW, params: ControllerParams = PARAMS
          ) -> tuple[Memory, np.ndarray, np.ndarray]:
    return step(state, lv, BEAMS, ranges, u, DT, params, SPEC)


def _single(mode: State, turn_left: float = 0.0, timer: float = 0.0) -> Memory:
    return Memory(np.array(mode, dtype=np.int8), np.array(turn_left), np.array(timer))


# --- eq. 6: uphill direction ------------------------------------------------------------


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.3, math.pi / 2, 3.0])
@pytest.mark.parametrize("bearing", [math.pi / 4, 3 * math.pi / 4, -3 * math.pi / 4, -math.pi / 4,
                                     0.0, math.pi / 2, -math.pi / 2, -math.pi])
@pytest.mark.parametrize("distance", [0.02, 0.05, 0.1])
def test_uphill_angle_symmetric_placements(heading: float, bearing: float,
                                           distance: float) -> None:
    # On the axes and diagonals of the robot frame eq. 6 gives the true bearing exactly.
    pose = np.array([0.7, 0.4, heading])
    world = heading + bearing
    source = pose[:2] + distance * np.array([math.cos(world), math.sin(world)])
    got = float(uphill_angle(_sensed(source, pose)))
    assert wrap_angle(np.array(got - bearing)) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("heading", [0.0, 1.1, -2.0, 2.9])
@pytest.mark.parametrize("bearing", [0.3, 1.2, 2.0, 2.9, -0.5, -1.4, -2.2, -3.0])
@pytest.mark.parametrize("distance", [0.03, 0.08])
def test_uphill_angle_general_placements(heading: float, bearing: float, distance: float) -> None:
    pose = np.array([0.7, 0.4, heading])
    world = heading + bearing
    source = pose[:2] + distance * np.array([math.cos(world), math.sin(world)])
    got = float(uphill_angle(_sensed(source, pose)))
    expected = _exact_uphill(bearing, distance, 0.06)
    assert wrap_angle(np.array(got - expected)) == pytest.approx(0.0, abs=1e-9)
    # A central difference over 3 cm: within a few degrees of the true bearing here.
    assert abs(float(wrap_angle(np.array(got - bearing)))) < math.radians(6.0)
    # The quadrant is kept (erratum 3): same signs of cos and sin as the true bearing.
    assert np.sign(math.cos(got)) == np.sign(math.cos(bearing))
    assert np.sign(math.sin(got)) == np.sign(math.sin(bearing))


def test_uphill_angle_hand_values() -> None:
    # values at Y+, X+, Y-, X-: gradient x = P1 - P3, y = P0 - P2 (erratum 2).
    got = uphill_angle(np.array([[0.0, 5.0, 0.0, 1.0],  # +x: 0
                                 [5.0, 0.0, 1.0, 0.0],  # +y (left): pi/2
                                 [1.0, 0.0, 5.0, 0.0],  # -y (right): -pi/2
                                 [0.0, 1.0, 0.0, 5.0],  # -x (behind): pi
                                 [3.0, 3.0, 1.0, 1.0],  # 45 deg left
                                 [1.0, 2.0, 3.0, 2.0 + math.sqrt(3.0) * 2.0]]))
    np.testing.assert_allclose(got, [0.0, math.pi / 2, -math.pi / 2, math.pi, math.pi / 4,
                                     math.atan2(-2.0, -2.0 * math.sqrt(3.0))], atol=1e-15)


# --- eq. 4-5: fusion ----------------------------------------------------------------------


def test_fused_heading_attractive_only_points_uphill() -> None:
    zero = np.zeros(4)
    assert float(fused_heading(np.array([10.0, 20.0, 10.0, 0.0]), zero)) == 0.0
    assert float(fused_heading(np.array([30.0, 20.0, 10.0, 20.0]), zero)) == pytest.approx(
        math.pi / 2, abs=1e-15)
    assert float(fused_heading(np.array([40.0, 50.0, 40.0, 10.0]) + [9, 0, 0, 0], zero)) == \
        pytest.approx(math.atan2(9.0, 40.0), abs=1e-15)


def test_fused_heading_repellent_only_points_downhill() -> None:
    zero = np.zeros(4)
    # Repellent rising to +x: go to -x (pi).
    got = float(fused_heading(zero, np.array([5.0, 10.0, 5.0, 0.0])))
    assert abs(float(wrap_angle(np.array(got - math.pi)))) < 1e-15
    # Repellent rising to the front-left: go back-right.
    got = float(fused_heading(zero, np.array([8.0, 8.0, 2.0, 2.0])))
    assert got == pytest.approx(-3 * math.pi / 4, abs=1e-15)
    # Rising to the right (-y): go left.
    got = float(fused_heading(zero, np.array([0.0, 3.0, 6.0, 3.0])))
    assert got == pytest.approx(math.pi / 2, abs=1e-15)


def test_fused_heading_equal_opposing_cancel_to_straight_on() -> None:
    # Attractive and repellent both rise to +x with the same mean: M_a + M_r = 0 -> 0 rad.
    same = np.array([10.0, 20.0, 10.0, 0.0])
    assert float(fused_heading(same, same)) == 0.0
    # All level: no gradient, straight on.
    assert float(fused_heading(np.full(4, 100.0), np.full(4, 50.0))) == 0.0
    # Attractive up to +x and repellent up to -x, equal means: both push to +x.
    assert float(fused_heading(same, same[[0, 3, 2, 1]])) == 0.0


def test_fused_heading_weights_by_the_means_eq5() -> None:
    a = np.array([60.0, 50.0, 40.0, 50.0])  # uphill +y, mean 50
    r = np.array([10.0, 30.0, 10.0, 10.0])  # uphill +x, mean 15 -> pushes to -x
    got = float(fused_heading(a, r))
    assert got == pytest.approx(math.atan2(50.0, -15.0), abs=1e-15)
    # General hand-made values: M = mean(a) * unit(grad a) - mean(r) * unit(grad r).
    a = np.array([12.0, 40.0, 7.0, 33.0])
    r = np.array([90.0, 20.0, 60.0, 70.0])
    ga = np.array([40.0 - 33.0, 12.0 - 7.0])
    gr = np.array([20.0 - 70.0, 90.0 - 60.0])
    m = a.mean() * ga / np.linalg.norm(ga) - r.mean() * gr / np.linalg.norm(gr)
    assert float(fused_heading(a, r)) == pytest.approx(math.atan2(m[1], m[0]), abs=1e-14)


def test_fused_heading_batch() -> None:
    rng = np.random.default_rng(8)
    a = rng.random((3, 4, 4)) * 255
    r = rng.random((3, 4, 4)) * 255
    got = fused_heading(a, r)
    assert got.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert got[i, j] == fused_heading(a[i, j], r[i, j])


# --- eq. 9-10: steering --------------------------------------------------------------------


@pytest.mark.parametrize("theta", [0.0, 0.3, -0.5, 0.75, -0.1])
def test_steer_is_eq9_eq10(theta: float) -> None:
    wheels, rate = steer(np.array(theta), 0.04, PARAMS, SPEC)
    g = PARAMS.turn_gain_m_s_rad
    np.testing.assert_allclose(wheels, [0.04 - g * theta, 0.04 + g * theta], rtol=0, atol=1e-15)
    assert float(rate) == pytest.approx(2 * g * theta / SPEC.wheel_base_m, abs=1e-13)
    # The rate is what the wheels give.
    _, from_wheels = body_velocity(wheels / SPEC.wheel_radius_m, SPEC)
    assert float(from_wheels) == pytest.approx(float(rate), abs=1e-12)


@pytest.mark.parametrize("theta", [0.76, 2.0, -1.0, math.pi, -math.pi])
def test_steer_caps_the_turn_rate(theta: float) -> None:
    # cap: max_turn_rate * wheel_base / 2 = 3 * 0.015 = 0.045 m/s per wheel.
    wheels, rate = steer(np.array(theta), 0.04, PARAMS, SPEC)
    s = math.copysign(1.0, theta)
    np.testing.assert_allclose(wheels, [0.04 - s * 0.045, 0.04 + s * 0.045], rtol=0, atol=1e-15)
    assert float(rate) == pytest.approx(s * PARAMS.max_turn_rate_rad_s, abs=1e-12)


def test_steer_batch_and_per_element_speed() -> None:
    theta = np.array([[0.1, -0.2], [3.0, 0.0]])
    wheels, rate = steer(theta, np.array([[0.04, 0.05], [0.0, 0.02]]), PARAMS, SPEC)
    assert wheels.shape == (2, 2, 2)
    np.testing.assert_allclose(wheels[0, 1], [0.05 + 0.012, 0.05 - 0.012], atol=1e-15)
    np.testing.assert_allclose(wheels[1, 0], [-0.045, 0.045], atol=1e-15)
    np.testing.assert_allclose(wheels[1, 1], [0.02, 0.02], atol=1e-15)
    assert rate.shape == (2, 2)


# --- the FSM ------------------------------------------------------------------------------


def test_initial_state() -> None:
    state = Memory.initial((2, 3))
    assert state.state.dtype == np.int8
    np.testing.assert_array_equal(state.state, State.START)
    np.testing.assert_array_equal(state.turn_left_rad, 0.0)
    np.testing.assert_array_equal(state.timer_s, 0.0)
    assert UNIFORMS_PER_STEP == 4


def test_start_without_pheromone_wanders_straight() -> None:
    state, wheels, release = _step(_single(State.START), _levels())
    assert int(state.state) == State.WANDER
    np.testing.assert_array_equal(wheels, [V_WHEEL, V_WHEEL])
    assert not release


def test_wander_turn_draw() -> None:
    # u0 below p_turn = 1 - exp(-dt / 3 s) draws theta_w = (2 u1 - 1) * pi / 3.
    p_turn = -math.expm1(-DT / PARAMS.wander_interval_s)
    u = np.array([p_turn * 0.999, 0.75, 0.5, 0.5])
    state, wheels, _ = _step(_single(State.WANDER), _levels(), u=u)
    theta_w = math.pi / 6
    g = PARAMS.turn_gain_m_s_rad
    assert int(state.state) == State.WANDER
    np.testing.assert_allclose(wheels * SPEC.wheel_radius_m, [0.04 - g * theta_w,
                                                              0.04 + g * theta_w], atol=1e-15)
    # The remaining turn shrinks by what this step turned.
    assert float(state.turn_left_rad) == pytest.approx(
        theta_w - 2 * g * theta_w / SPEC.wheel_base_m * DT, abs=1e-12)
    # u0 just above p_turn: no draw, the remaining turn goes on.
    u = np.array([p_turn * 1.001, 0.0, 0.5, 0.5])
    state2, wheels2, _ = _step(state, _levels(), u=u)
    left = float(state.turn_left_rad)
    np.testing.assert_allclose(wheels2 * SPEC.wheel_radius_m, [0.04 - g * left, 0.04 + g * left],
                               atol=1e-15)


def test_guided_when_attractive_mean_reaches_the_threshold() -> None:
    # Mean 40 = guide_threshold (inclusive), uphill to the left: steer left, capped.
    state, wheels, release = _step(_single(State.WANDER), _levels(blue=[50.0, 40.0, 30.0, 40.0]))
    assert int(state.state) == State.GUIDED
    np.testing.assert_allclose(wheels * SPEC.wheel_radius_m, [0.04 - 0.045, 0.04 + 0.045],
                               atol=1e-15)
    assert not release
    # Just below the threshold: still wandering, straight on.
    state, wheels, _ = _step(_single(State.START), _levels(blue=[49.9, 39.9, 29.9, 39.9]))
    assert int(state.state) == State.WANDER
    np.testing.assert_array_equal(wheels, [V_WHEEL, V_WHEEL])


def test_guided_steers_to_the_fused_heading() -> None:
    blue = [100.0, 104.0, 96.0, 96.0]  # uphill atan2(4, 8)
    red = [0.0, 3.0, 6.0, 3.0]  # rising to the right: pushes left
    lv = _levels(blue=blue, red=red)
    theta = float(fused_heading(np.array(blue), np.array(red)))
    expected = math.atan2(99.0 * 4 / math.hypot(4, 8) + 3.0, 99.0 * 8 / math.hypot(4, 8))
    assert theta == pytest.approx(expected, abs=1e-14)
    state, wheels, _ = _step(_single(State.GUIDED), lv)
    g = PARAMS.turn_gain_m_s_rad
    assert int(state.state) == State.GUIDED
    np.testing.assert_allclose(wheels * SPEC.wheel_radius_m, [0.04 - g * theta, 0.04 + g * theta],
                               atol=1e-15)


def test_guided_back_to_wander_when_the_pheromone_fades() -> None:
    state, wheels, _ = _step(_single(State.GUIDED, turn_left=0.4), _levels(blue=[10.0] * 4))
    assert int(state.state) == State.WANDER
    assert float(state.turn_left_rad) == 0.0  # a guided turn is not carried into wandering
    np.testing.assert_array_equal(wheels, [V_WHEEL, V_WHEEL])


def test_channels_follow_the_params() -> None:
    # Attractive on blue (erratum 1): a strong red or green reading does not guide.
    lv = np.zeros((4, 3))
    lv[:, RED] = 200.0
    lv[:, GREEN] = 200.0
    state, _, _ = _step(_single(State.START), lv)
    assert int(state.state) == State.WANDER
    swapped = ControllerParams(attractive_channel=Channel.GREEN, repellent_channel=Channel.RED)
    state, _, _ = _step(_single(State.START), lv, params=swapped)
    assert int(state.state) == State.GUIDED
    assert Channel.RED.index == RED and Channel.GREEN.index == GREEN and Channel.BLUE.index == BLUE


@pytest.mark.parametrize("mode", [State.START, State.WANDER, State.GUIDED])
def test_stop_then_release(mode: State) -> None:
    state, wheels, release = _step(_single(mode), _levels(blue=[235.0] * 4))
    assert int(state.state) == State.STOPPING
    np.testing.assert_array_equal(wheels, [0.0, 0.0])
    assert not release
    # Next reading (whatever it is): request the release, now STOPPED.
    state, wheels, release = _step(state, _levels())
    assert int(state.state) == State.STOPPED
    np.testing.assert_array_equal(wheels, [0.0, 0.0])
    assert bool(release) is True
    # STOPPED stays stopped, asks once only, and ignores obstacles.
    for ranges in (CLEAR, np.array([0.0, 0.0, 0.0])):
        state, wheels, release = _step(state, _levels(blue=[255.0] * 4), ranges=ranges)
        assert int(state.state) == State.STOPPED
        np.testing.assert_array_equal(wheels, [0.0, 0.0])
        assert not release


def test_stop_has_priority_over_avoidance() -> None:
    state, wheels, _ = _step(_single(State.GUIDED), _levels(blue=[240.0] * 4),
                             ranges=np.array([0.0, 0.01, 0.0]))
    assert int(state.state) == State.STOPPING
    np.testing.assert_array_equal(wheels, [0.0, 0.0])


def test_no_release_params_stop_directly_and_never_request() -> None:
    params = ControllerParams(release=False)
    state, wheels, release = _step(_single(State.GUIDED), _levels(blue=[250.0] * 4), params=params)
    assert int(state.state) == State.STOPPED
    np.testing.assert_array_equal(wheels, [0.0, 0.0])
    assert not release
    for _ in range(5):
        state, wheels, release = _step(state, _levels(blue=[250.0] * 4), params=params)
        assert int(state.state) == State.STOPPED
        np.testing.assert_array_equal(wheels, [0.0, 0.0])
        assert not release


@pytest.mark.parametrize("beam, sign", [(2, -1.0), (0, 1.0)])  # left beam: turn right
def test_avoidance_turns_away_then_runs_straight_then_wanders(beam: int, sign: float) -> None:
    params = ControllerParams(avoid_straight_s=0.6, avoid_turn_max_rad=math.pi)
    ranges = CLEAR.copy()
    ranges[beam] = 0.02  # within avoid_range_m = 0.03
    u = np.array([0.99, 0.5, 0.5, 0.5])  # avoid angle pi/2 + 0.5 * pi/2 = 3 pi / 4
    state, wheels, release = _step(_single(State.WANDER), _levels(), ranges, u, params)
    assert int(state.state) == State.AVOID_TURN
    assert not release
    # Turning on the spot at the capped rate (3 rad/s): rims at -+0.045 m/s.
    np.testing.assert_allclose(wheels * SPEC.wheel_radius_m, [-sign * 0.045, sign * 0.045],
                               atol=1e-15)
    assert float(state.turn_left_rad) == pytest.approx(sign * (3 * math.pi / 4 - 0.6), abs=1e-12)
    assert np.sign(float(state.turn_left_rad)) == sign
    turned = float(body_velocity(wheels, SPEC)[1]) * DT
    modes = [int(state.state)]
    # The obstacle is gone; the turn continues whatever the pheromones say.
    while int(state.state) == State.AVOID_TURN:
        state, wheels, _ = _step(state, _levels(blue=[200.0, 100.0, 0.0, 100.0]), CLEAR, u,
                                 params)
        modes.append(int(state.state))
        if modes[-2] == State.AVOID_TURN:
            speed, rate = body_velocity(wheels, SPEC)
            assert float(speed) == pytest.approx(0.0, abs=1e-15)
            turned += float(rate) * DT
        assert len(modes) < 10
    # 3 pi / 4 at 0.6 rad per step: 3 full steps and a shorter last one.
    assert modes == [State.AVOID_TURN] * 3 + [State.AVOID_STRAIGHT]
    assert turned == pytest.approx(sign * 3 * math.pi / 4, abs=1e-12)
    assert float(state.timer_s) == pytest.approx(0.6, abs=1e-15)
    # Straight for avoid_straight_s (3 steps of 0.2 s), ignoring the pheromones, then wander.
    straight_modes = []
    for _ in range(3):
        state, wheels, _ = _step(state, _levels(blue=[200.0, 100.0, 0.0, 100.0]), CLEAR,
                                 NO_DRAW, params)
        np.testing.assert_array_equal(wheels, [V_WHEEL, V_WHEEL])
        straight_modes.append(int(state.state))
    assert straight_modes == [State.AVOID_STRAIGHT, State.AVOID_STRAIGHT, State.WANDER]


@pytest.mark.parametrize("seconds, steps", [(0.2, 1), (0.4, 2), (0.5, 3), (0.6, 3), (1.0, 5)])
def test_straight_run_lasts_avoid_straight_s_rounded_up_to_steps(seconds: float,
                                                                  steps: int) -> None:
    params = ControllerParams(avoid_straight_s=seconds)
    state = _single(State.AVOID_TURN, turn_left=0.3)
    state, _, _ = _step(state, _levels(), params=params)  # the turn ends within this step
    assert int(state.state) == State.AVOID_STRAIGHT
    count = 0
    while int(state.state) == State.AVOID_STRAIGHT:
        state, wheels, _ = _step(state, _levels(), params=params)
        np.testing.assert_array_equal(wheels, [V_WHEEL, V_WHEEL])
        count += 1
        assert count < 20
    assert int(state.state) == State.WANDER
    assert count == steps


def test_avoidance_straight_ahead_picks_a_side_from_u3() -> None:
    ranges = np.array([np.inf, 0.01, np.inf])
    params = ControllerParams(avoid_turn_max_rad=math.pi)
    left, _, _ = _step(_single(State.WANDER), _levels(), ranges, np.array([0.99, 0.0, 0.0, 0.7]),
                       params)
    right, _, _ = _step(_single(State.WANDER), _levels(), ranges,
                        np.array([0.99, 0.0, 0.2, 0.3]), params)
    # Turn = avoid_turn_min + u2 * (max - min); u3 >= 0.5: left, else right.
    assert float(left.turn_left_rad) == pytest.approx(math.pi / 2 - 0.6, abs=1e-12)
    assert float(right.turn_left_rad) == pytest.approx(-(math.pi / 2 + 0.1 * math.pi) + 0.6,
                                                       abs=1e-12)


def test_avoidance_uses_the_nearest_beam() -> None:
    # Left beam nearer than the right beam: turn right.
    state, _, _ = _step(_single(State.GUIDED), _levels(blue=[50.0] * 4),
                        np.array([0.025, np.inf, 0.01]))
    assert int(state.state) == State.AVOID_TURN
    assert float(state.turn_left_rad) < 0.0
    # Beyond avoid_range_m: no avoidance.
    state, _, _ = _step(_single(State.GUIDED), _levels(blue=[50.0] * 4),
                        np.array([0.031, 0.04, np.inf]))
    assert int(state.state) == State.GUIDED


def test_obstacle_during_the_straight_run_restarts_avoidance() -> None:
    state, wheels, _ = _step(_single(State.AVOID_STRAIGHT, timer=0.4), _levels(),
                             np.array([0.01, np.inf, np.inf]))
    assert int(state.state) == State.AVOID_TURN
    assert float(state.turn_left_rad) > 0.0  # obstacle on the right: turn left
    np.testing.assert_allclose(wheels * SPEC.wheel_radius_m, [-0.045, 0.045], atol=1e-15)


def _random_batch(rng: np.random.Generator, shape: tuple[int, ...]
                  ) -> tuple[Memory, np.ndarray, np.ndarray, np.ndarray]:
    mode = rng.integers(0, len(State), shape).astype(np.int8)
    turn = rng.uniform(-3.0, 3.0, shape)
    turn = np.where(rng.random(shape) < 0.2, 0.0, turn)
    timer = rng.uniform(0.0, 0.6, shape)
    state = Memory(mode, turn, timer)
    lv = rng.uniform(0.0, 255.0, shape + (4, 3))
    lv[..., BLUE] += rng.choice([-200.0, 0.0, 100.0], shape)[..., None]
    lv = np.clip(lv, 0.0, 255.0)
    ranges = np.where(rng.random(shape + (3,)) < 0.7, np.inf, rng.uniform(0.0, 0.05, shape + (3,)))
    u = rng.random(shape + (4,))
    return state, lv, ranges, u


def test_batch_gives_the_per_robot_results() -> None:
    rng = np.random.default_rng(12)
    shape = (3, 4)
    state, lv, ranges, u = _random_batch(rng, shape)
    beams = np.broadcast_to(BEAMS, shape + (3,))
    for _ in range(6):  # a few steps, so several transitions happen
        new, wheels, release = step(state, lv, beams, ranges, u, DT, PARAMS, SPEC)
        assert new.state.shape == shape and wheels.shape == shape + (2,)
        assert release.shape == shape
        for i in range(3):
            for j in range(4):
                one = Memory(state.state[i, j:j + 1], state.turn_left_rad[i, j:j + 1],
                                      state.timer_s[i, j:j + 1])
                s1, w1, r1 = step(one, lv[i, j:j + 1], BEAMS[None], ranges[i, j:j + 1],
                                  u[i, j:j + 1], DT, PARAMS, SPEC)
                assert s1.state[0] == new.state[i, j]
                assert s1.turn_left_rad[0] == new.turn_left_rad[i, j]
                assert s1.timer_s[0] == new.timer_s[i, j]
                np.testing.assert_array_equal(w1[0], wheels[i, j])
                assert r1[0] == release[i, j]
        state = new
        _, lv, ranges, u = _random_batch(rng, shape)
    assert len(set(state.state.ravel().tolist())) > 2


def test_params_reject_inconsistent_thresholds() -> None:
    with pytest.raises(ValueError, match=r"guide_threshold 240.0 must be <= stop_threshold 235.0"):
        ControllerParams(guide_threshold=240.0)
    with pytest.raises(ValueError, match=r"avoid_turn_min_rad 3.5 must be <= avoid_turn_max_rad"):
        ControllerParams(avoid_turn_min_rad=3.5)


def test_perceive_divides_the_rgb_counts_by_counts_per_level_and_drops_clear() -> None:
    raw = np.array([[128, 0, 32640, 32768]] * 4, dtype=np.uint16)
    np.testing.assert_array_equal(perceive(raw, SPEC), [[1.0, 0.0, 255.0]] * 4)


def test_draw_uniforms_in_blocks_equals_one_step_at_a_time() -> None:
    block = draw_uniforms(robot_rng(3, 2), np.empty((5, UNIFORMS_PER_STEP)))
    one = robot_rng(3, 2)
    steps = [draw_uniforms(one, np.empty(UNIFORMS_PER_STEP)) for _ in range(5)]
    np.testing.assert_array_equal(block, np.array(steps))
    with pytest.raises(ValueError, match=r"uniforms shape \(5, 3\): expected \[\.\.\., 4\]"):
        draw_uniforms(one, np.empty((5, 3)))


def test_after_release_keeps_the_new_memory_where_taken_and_the_old_elsewhere() -> None:
    old = Memory(np.array([State.STOPPING, State.STOPPING], dtype=np.int8), np.zeros(2),
                 np.zeros(2))
    new = Memory(np.array([State.STOPPED, State.STOPPED], dtype=np.int8), np.ones(2),
                 np.ones(2))
    kept = after_release(new, old, np.array([True, False]))
    assert kept.state.tolist() == [State.STOPPED, State.STOPPING]
    assert kept.turn_left_rad.tolist() == [1.0, 0.0] and kept.timer_s.tolist() == [1.0, 0.0]
