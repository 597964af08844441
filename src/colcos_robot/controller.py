"""The paper's robot controller: the FSM of Fig. 3, eq. 4-7 (with atan2) and eq. 9-10.

Every function works on arrays with any leading batch shape ``[..., ]`` (trials, robots):
one robot in the ROS node is a batch of one, the batch engine passes ``[trials, robots]``.
The controller sees only its sensors: screen levels under its four colour sensors and the
front proximity ranges. Randomness comes in as uniforms ``u[..., 4]`` drawn by the caller
from the robot's own stream, four per step whatever the state, so that any caller that
draws from the same stream reproduces the same run.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from colcos_interfaces_py.controller_params import ControllerParams
from colcos_interfaces_py.spec import RobotSpec

UNIFORMS_PER_STEP = 4
_WANDER_DRAW, _WANDER_ANGLE, _AVOID_ANGLE, _AVOID_SIDE = range(UNIFORMS_PER_STEP)


class State(enum.IntEnum):
    """States of the FSM (paper Fig. 3); avoidance has a turn and a straight phase."""

    START = 0
    WANDER = 1
    GUIDED = 2
    AVOID_TURN = 3
    AVOID_STRAIGHT = 4
    STOPPING = 5  # stop condition met, standing still; releases at the next reading
    STOPPED = 6


def _table(*states: State) -> np.ndarray:
    table = np.zeros(len(State), dtype=bool)
    table[list(states)] = True
    return table


_MOVING = _table(State.START, State.WANDER, State.GUIDED, State.AVOID_STRAIGHT)  # wheels turning
_SEEKING = _table(State.START, State.WANDER, State.GUIDED)  # looking for a goal
_STILL = ~_table(State.START, State.WANDER, State.GUIDED, State.AVOID_TURN, State.AVOID_STRAIGHT)
# Next state when no condition fires: seeking robots wander, the others keep their state.
_WANDER, _GUIDED, _AVOID_TURN, _AVOID_STRAIGHT, _STOPPING, _STOPPED = (
    int(m) for m in (State.WANDER, State.GUIDED, State.AVOID_TURN, State.AVOID_STRAIGHT,
                     State.STOPPING, State.STOPPED))  # plain ints: enum look-ups are slow
_NEXT = np.array([State.WANDER, State.WANDER, State.WANDER, State.AVOID_TURN, State.AVOID_STRAIGHT,
                  State.STOPPED, State.STOPPED], dtype=np.int8)


@dataclass(frozen=True)
class Memory:
    """Per-robot controller memory, arrays of one batch shape."""

    state: np.ndarray  # int8, State values
    turn_left_rad: np.ndarray  # remaining wander or avoidance turn (+ = left)
    timer_s: np.ndarray  # remaining straight run after an avoidance turn

    @classmethod
    def initial(cls, shape: tuple[int, ...]) -> Memory:
        return cls(np.full(shape, State.START, dtype=np.int8), np.zeros(shape), np.zeros(shape))


def perceive(counts: np.ndarray, spec: RobotSpec) -> np.ndarray:
    """Screen levels ``[..., 4, 3]`` (0-255 scale) the robot infers from its sensors' raw
    R, G, B counts ``[..., 4, 4]`` (the inverse of the sensor's counts per level)."""
    return counts[..., :3].astype(np.float64) / spec.counts_per_level


def draw_uniforms(rng: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """Fill ``out[..., UNIFORMS_PER_STEP]`` (one row a step) from a robot's own stream.

    One step's row is the next four uniforms of the stream, whatever the state: drawing
    many steps at once (the batch engine) or one at a time (the robot node) gives the same.
    """
    if out.shape[-1] != UNIFORMS_PER_STEP:
        raise ValueError(f"uniforms shape {out.shape}: expected [..., {UNIFORMS_PER_STEP}]")
    rng.random(out=out)
    return out


def after_release(new: Memory, old: Memory, taken: np.ndarray | bool) -> Memory:
    """The memory once a release request is answered: ``new`` where the release is taken
    as made (``colcos_interfaces_py.release.taken``), else ``old``, so that the robot asks
    again at its next reading."""
    return Memory(np.where(taken, new.state, old.state),
                  np.where(taken, new.turn_left_rad, old.turn_left_rad),
                  np.where(taken, new.timer_s, old.timer_s))


def _mean4(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Mean of the four sensors ``values[..., 4]``, added in sensor order (as ``mean`` adds
    four values; written out, it saves the reduction's set-up on small batches)."""
    return (((values[..., 0] + values[..., 1]) + values[..., 2]) + values[..., 3]) / 4.0


def unit_gradient(values: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit vector (x, y) up the gradient in the robot frame (eq. 6, errata 2 and 3); zero
    where the four values are level.

    ``values[..., j]`` is sensor j at Y+, X+, Y-, X-; the gradient's x component is
    ``P1 - P3`` and its y component ``P0 - P2``.
    """
    gx = values[..., 1] - values[..., 3]
    gy = values[..., 0] - values[..., 2]
    norm = np.hypot(gx, gy)
    slope = norm > 0
    if slope.all():
        return gx / norm, gy / norm
    return (np.divide(gx, norm, out=np.zeros_like(gx), where=slope),
            np.divide(gy, norm, out=np.zeros_like(gy), where=slope))


def fused_heading(attractive: NDArray[np.float64],
                  repellent: NDArray[np.float64]) -> NDArray[np.float64]:
    """Desired heading in the robot frame (eq. 4-5): direction of M_a + M_r.

    M_a has the attractive mean as length and points uphill; M_r has the repellent mean as
    length and points downhill (theta_r + pi). Both are fused on the 0-255 screen-level
    scale (erratum 4). Where M is zero the robot keeps straight on (0 rad).
    """
    a_mean, r_mean = _mean4(attractive), _mean4(repellent)
    ax, ay = unit_gradient(attractive)
    rx, ry = unit_gradient(repellent)
    return np.arctan2(a_mean * ay - r_mean * ry, a_mean * ax - r_mean * rx)


def steer(heading_error: np.ndarray, speed: np.ndarray | float, params: ControllerParams,
          spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """Wheel rim speeds (m/s) of eq. 9-10, ``R = v_b -+ G_t * theta``, turn rate capped.

    Returns ``(wheels[..., 2] (left, right) in m/s, turn rate in rad/s)``.
    """
    cap = params.max_turn_rate_rad_s * spec.wheel_base_m / 2.0
    diff = np.minimum(np.maximum(params.turn_gain_m_s_rad * heading_error, -cap), cap)
    wheels = np.empty(np.broadcast_shapes(np.shape(diff), np.shape(speed)) + (2,))
    np.subtract(speed, diff, out=wheels[..., 0])
    np.add(speed, diff, out=wheels[..., 1])
    return wheels, 2.0 * diff / spec.wheel_base_m


def step(memory: Memory, levels: np.ndarray, beam_angles: np.ndarray,
         ranges: np.ndarray, u: np.ndarray, dt: float, params: ControllerParams,
         spec: RobotSpec) -> tuple[Memory, np.ndarray, np.ndarray]:
    """One control step for every robot of the batch.

    Args:
        memory: the controller's memory from the previous step.
        levels: ``[..., 4, 3]`` screen levels (0-255 scale) of R, G, B under each sensor.
        beam_angles: ``[..., K]`` proximity beam directions in the robot frame (rad).
        ranges: ``[..., K]`` proximity ranges, surface to surface (m), +inf = nothing.
        u: ``[..., 4]`` uniforms in [0, 1) from the robot's own stream.
        dt: control period (s).

    Returns:
        ``(new memory, wheel speeds [..., 2] (left, right) in rad/s, release request [...])``.
    """
    lead = memory.state.shape
    k = ranges.shape[-1]
    state = memory.state.reshape(-1)
    colours = levels.reshape(-1, 4, levels.shape[-1])
    attractive = colours[..., params.attractive_channel.index]
    a_mean = _mean4(attractive)
    u = u.reshape(-1, UNIFORMS_PER_STEP)
    turn_left = memory.turn_left_rad.reshape(-1).copy()
    timer = memory.timer_s.reshape(-1).copy()

    # The conditions of Fig. 3 as masks, each robot in exactly one branch (stop_now is
    # within seeking, seeking within moving, guide_threshold <= stop_threshold).
    seeking = _SEEKING[state]
    stop_now = seeking & (a_mean >= params.stop_threshold)
    beam_ranges = ranges.reshape(-1, k)
    nearest_range = beam_ranges[:, 0]
    for beam in range(1, k):  # the nearest of the beams (a minimum over a short axis is slow)
        nearest_range = np.minimum(nearest_range, beam_ranges[:, beam])
    near = (_MOVING[state] ^ stop_now) & (nearest_range <= params.avoid_range_m)
    free = seeking & ~(stop_now | near)
    guided = free & (a_mean >= params.guide_threshold)
    wander = free ^ guided
    release = state == _STOPPING
    new_state = _NEXT[state]
    new_state[guided] = _GUIDED
    new_state[stop_now] = _STOPPING if params.release else _STOPPED

    # Avoidance: a sharp turn away from the obstacle, on the spot, then a straight run.
    hit = near.nonzero()[0]
    if hit.size:
        nearest = np.argmin(beam_ranges[hit], axis=-1)
        beams = np.broadcast_to(beam_angles, ranges.shape).reshape(-1, k)
        side = np.sign(beams[hit, nearest])
        u_hit = u[hit]
        side = np.where(side == 0, np.where(u_hit[:, _AVOID_SIDE] < 0.5, 1.0, -1.0), side)
        avoid_angle = params.avoid_turn_min_rad + u_hit[:, _AVOID_ANGLE] * (
            params.avoid_turn_max_rad - params.avoid_turn_min_rad)
        turn_left[hit] = -side * avoid_angle
        new_state[hit] = _AVOID_TURN
    turning = ((state == _AVOID_TURN) | near).nonzero()[0]
    if turning.size:
        left = turn_left[turning]
        rate = np.sign(left) * np.minimum(params.max_turn_rate_rad_s, np.abs(left) / dt)
        half = rate * spec.wheel_base_m / 2.0
        left = left - rate * dt
        turn_done = turning[np.abs(left) <= 1e-9]
        new_state[turn_done] = _AVOID_STRAIGHT
        timer[turn_done] = params.avoid_straight_s
    straight = ((state == _AVOID_STRAIGHT) & ~near).nonzero()[0]
    if straight.size:
        timer[straight] -= dt
        new_state[straight[timer[straight] <= 1e-9]] = _WANDER

    # Wandering: a random turn theta_w at exponential intervals, steered like eq. 9-10.
    p_turn = -math.expm1(-dt / params.wander_interval_s)
    turn_left[wander & (state == _GUIDED)] = 0.0
    draw = (wander & (u[:, _WANDER_DRAW] < p_turn)).nonzero()[0]
    turn_left[draw] = (2.0 * u[draw, _WANDER_ANGLE] - 1.0) * params.wander_turn_max_rad
    # Pheromone-guided motion: steer to the fused heading of eq. 4-5.
    error = turn_left.copy()
    error[straight] = 0.0
    steered = guided.nonzero()[0]
    if steered.size:
        picked = colours[steered]
        error[steered] = fused_heading(picked[..., params.attractive_channel.index],
                                       picked[..., params.repellent_channel.index])
    wheels, steer_rate = steer(error, params.base_speed_m_s, params, spec)
    turn_left[wander] -= steer_rate[wander] * dt
    if turning.size:
        turn_left[turning] = left
        wheels[turning, 0] = -half
        wheels[turning, 1] = half
    wheels[_STILL[state] | stop_now] = 0.0
    wheels /= spec.wheel_radius_m
    new_memory = Memory(new_state.reshape(lead), turn_left.reshape(lead),
                        timer.reshape(lead))
    return new_memory, wheels.reshape(lead + (2,)), release.reshape(lead)
