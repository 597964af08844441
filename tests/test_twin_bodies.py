"""The twin's bodies: the World's motion and contacts on a batch of one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_arena.trial import Simulation
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import ArenaConfig, load
from colcos_twin.bodies import Bodies
from colcos_twin.errors import TwinError

ARENA = ArenaConfig()
R = DEFAULT_SPEC.radius_m


def test_equal_wheels_move_straight_by_v_t() -> None:
    bodies = Bodies(np.array([[0.5, 0.4, 0.3]]), DEFAULT_SPEC, ARENA)
    bodies.set_wheels(0, 4.0, 4.0)  # rim 4 cm/s
    for _ in range(250):
        bodies.step(0.01)
    v_t = 4.0 * DEFAULT_SPEC.wheel_radius_m * 2.5
    x, y, th = bodies.poses[0]
    assert abs(x - (0.5 + v_t * math.cos(0.3))) < 1e-12
    assert abs(y - (0.4 + v_t * math.sin(0.3))) < 1e-12
    assert abs(th - 0.3) < 1e-15  # wrap_angle rounds to the nearest ulps
    assert bodies.wheels.tolist() == [[4.0, 4.0]]


def test_opposite_wheels_turn_on_the_spot() -> None:
    bodies = Bodies(np.array([[0.5, 0.4, 0.0]]), DEFAULT_SPEC, ARENA)
    bodies.set_wheels(0, -3.0, 3.0)  # 2 * 3 rad/s * 1 cm / 3 cm = 2 rad/s
    for _ in range(50):
        bodies.step(0.01)
    x, y, th = bodies.poses[0]
    assert (x, y) == (0.5, 0.4)
    assert abs(th - 1.0) < 1e-12


def test_commands_beyond_the_limit_run_at_the_limit() -> None:
    bodies = Bodies(np.array([[0.5, 0.4, 0.0]]), DEFAULT_SPEC, ARENA)
    bodies.set_wheels(0, 25.0, -1e9)
    limit = DEFAULT_SPEC.max_wheel_speed_rad_s
    assert bodies.wheels.tolist() == [[limit, -limit]]


def test_bodies_driven_into_each_other_stay_apart() -> None:
    bodies = Bodies(np.array([[0.5, 0.4, 0.0], [0.6, 0.4, math.pi]]), DEFAULT_SPEC, ARENA)
    bodies.set_wheels(0, 10.0, 10.0)
    bodies.set_wheels(1, 10.0, 10.0)
    closest = math.inf
    for _ in range(200):  # the 6 cm gap closes after 0.3 s; pushed against each other 1.7 s
        bodies.step(0.01)
        a, b = bodies.poses[:, :2]
        dx, dy = a - b
        closest = min(closest, math.sqrt(dx * dx + dy * dy))
    assert closest >= 2.0 * R
    assert closest < 2.0 * R + 1e-9  # they did touch
    assert bodies.poses[:, 1].tolist() == [0.4, 0.4]  # pushed along the centre line only


def test_a_body_driven_into_a_wall_stays_inside() -> None:
    bodies = Bodies(np.array([[0.1, 0.4, math.pi], [1.3, 0.7, math.pi / 4]]), DEFAULT_SPEC,
                    ARENA)
    bodies.set_wheels(0, 10.0, 10.0)
    bodies.set_wheels(1, 10.0, 10.0)
    for _ in range(300):
        bodies.step(0.01)
    poses = bodies.poses
    assert poses[0, :2].tolist() == [R, 0.4]
    assert poses[1, :2].tolist() == [ARENA.width_m - R, ARENA.height_m - R]


def test_bodies_move_as_the_simulation_for_the_same_commands() -> None:
    config = load(None, {"robots.count": 8})
    sim = Simulation(config, [5], DEFAULT_SPEC)
    # Six robots on a 10 cm circle facing its centre (they meet there), two elsewhere.
    angles = np.arange(6) * (2.0 * np.pi / 6.0)
    ring = np.stack([0.7 + 0.1 * np.cos(angles), 0.4 + 0.1 * np.sin(angles),
                     angles - np.pi], axis=-1)
    sim.poses = np.concatenate([ring, [[0.1, 0.1, -2.0], [1.2, 0.6, 0.5]]])[None]
    bodies = Bodies(sim.poses[0], DEFAULT_SPEC, config.arena)
    rng = np.random.default_rng(11)
    touched = 0
    for k in range(150):
        wheels = np.full((8, 2), 10.0) if k < 10 else rng.uniform(-14.0, 14.0, (8, 2))
        wheels[rng.random(8) < 0.15] = 0.0  # some stand still (fixed in contacts)
        sim.apply(wheels[None])
        for i, (left, right) in enumerate(wheels):
            bodies.set_wheels(i, float(left), float(right))
        sim.advance()
        bodies.step(config.dt)
        assert np.array_equal(bodies.poses, sim.poses[0]), f"step {k}"
        assert np.array_equal(bodies.wheels, sim.wheels[0])
        d = np.linalg.norm(bodies.poses[:, None, :2] - bodies.poses[None, :, :2], axis=-1)
        touched += int((d[np.triu_indices(8, 1)] < 2.0 * R + 1e-6).any())
    assert touched > 0  # the contacts were exercised


@pytest.mark.parametrize("poses, message", [
    (np.zeros((2, 2)), r"start poses of shape \(2, 2\): expected \[N, 3\]"),
    (np.array([[0.01, 0.4, 0.0]]), r"start pose 0 \[0.01, 0.4, 0.0\] is not inside"),
    (np.array([[0.5, 0.4, 0.0], [0.53, 0.4, 0.0]]), r"start poses \[0, 1\] overlap"),
])
def test_bad_start_poses_are_refused(poses: np.ndarray, message: str) -> None:
    with pytest.raises(TwinError, match=message):
        Bodies(poses, DEFAULT_SPEC, ARENA)


def test_bad_commands_and_steps_are_refused() -> None:
    bodies = Bodies(np.array([[0.5, 0.4, 0.0]]), DEFAULT_SPEC, ARENA)
    with pytest.raises(TwinError, match=r"body 1: expected an index 0 \.\. 0"):
        bodies.set_wheels(1, 0.0, 0.0)
    with pytest.raises(TwinError, match=r"body 0 right wheel speed nan rad/s"):
        bodies.set_wheels(0, 0.0, math.nan)
    with pytest.raises(TwinError, match=r"step dt 0.0 s: expected a finite number > 0"):
        bodies.step(0.0)
