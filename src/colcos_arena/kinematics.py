"""Differential-drive motion, integrated exactly over a control step (constant wheel speeds)."""

from __future__ import annotations

import numpy as np

from colcos_interfaces_py.spec import RobotSpec


def body_velocity(wheels_rad_s: np.ndarray, spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """(forward speed m/s, turn rate rad/s) of wheel speeds ``[..., 2]`` (left, right)."""
    rims = wheels_rad_s * spec.wheel_radius_m
    return (rims[..., 0] + rims[..., 1]) / 2.0, (rims[..., 1] - rims[..., 0]) / spec.wheel_base_m


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle(s) wrapped into [-pi, pi)."""
    wrapped = (angle + np.pi) % (2.0 * np.pi) - np.pi
    return np.where(wrapped >= np.pi, wrapped - 2.0 * np.pi, wrapped)  # rounding can give +pi


def integrate(poses: np.ndarray, speed: np.ndarray, rate: np.ndarray, dt: float) -> np.ndarray:
    """Poses ``[..., 3]`` (x, y, heading) after ``dt`` on the arc of (speed, rate)."""
    x, y, th = poses[..., 0], poses[..., 1], poses[..., 2]
    th_new = th + rate * dt
    turning = np.abs(rate) > 1e-12
    safe = np.where(turning, rate, 1.0)
    dx = np.where(turning, speed / safe * (np.sin(th_new) - np.sin(th)), speed * dt * np.cos(th))
    dy = np.where(turning, -speed / safe * (np.cos(th_new) - np.cos(th)),
                  speed * dt * np.sin(th))
    return np.stack([x + dx, y + dy, wrap_angle(th_new)], axis=-1)
