"""Differential-drive motion, integrated exactly over a control step (constant wheel speeds)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from colcos_interfaces_py.spec import RobotSpec


def body_velocity(wheels_rad_s: np.ndarray, spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """(forward speed m/s, turn rate rad/s) of wheel speeds ``[..., 2]`` (left, right)."""
    rims = wheels_rad_s * spec.wheel_radius_m
    return (rims[..., 0] + rims[..., 1]) / 2.0, (rims[..., 1] - rims[..., 0]) / spec.wheel_base_m


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle(s) wrapped into [-pi, pi)."""
    wrapped = np.add(angle, np.pi, out=np.empty(np.shape(angle)))
    np.remainder(wrapped, 2.0 * np.pi, out=wrapped)
    wrapped -= np.pi
    over = wrapped >= np.pi  # rounding can give +pi
    if over.any():
        wrapped[over] -= 2.0 * np.pi
    return wrapped


def integrate(poses: np.ndarray, speed: np.ndarray, rate: np.ndarray, dt: float) -> np.ndarray:
    """Poses ``[..., 3]`` (x, y, heading) after ``dt`` on the arc of (speed, rate)."""
    x, y, th = poses[..., 0], poses[..., 1], poses[..., 2]
    th_new = th + rate * dt
    turning = np.abs(rate) > 1e-12
    safe = np.where(turning, rate, 1.0)
    sin, cos = np.sin(th), np.cos(th)
    dx = np.where(turning, speed / safe * (np.sin(th_new) - sin), speed * dt * cos)
    dy = np.where(turning, -speed / safe * (np.cos(th_new) - cos), speed * dt * sin)
    moved = np.empty(np.shape(th_new) + (3,))
    np.add(x, dx, out=moved[..., 0])
    np.add(y, dy, out=moved[..., 1])
    moved[..., 2] = wrap_angle(th_new)
    return moved
