"""The robots' bodies on the screen: wheels, motion and contacts, as the World moves them.

The same functions as ``colcos_arena.trial.Simulation.advance`` (``kinematics.body_velocity``,
``kinematics.integrate``, ``collisions.resolve`` with the standing robots fixed), on a batch
of one; only the step is the twin's own (its physics rate instead of the control period).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from colcos_arena import collisions, kinematics
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import ArenaConfig
from colcos_twin.errors import TwinError


class Bodies:
    """``N`` differential-drive bodies in the arena, each running its latest wheel speeds."""

    def __init__(self, poses: NDArray[np.float64], spec: RobotSpec,
                 arena: ArenaConfig) -> None:
        start = np.array(poses, dtype=np.float64)
        if start.ndim != 2 or start.shape[1] != 3 or not np.isfinite(start).all():
            raise TwinError(f"start poses of shape {start.shape}: expected [N, 3] finite "
                            "(x m, y m, heading rad)")
        r = spec.radius_m
        inside = ((start[:, 0] >= r) & (start[:, 0] <= arena.width_m - r)
                  & (start[:, 1] >= r) & (start[:, 1] <= arena.height_m - r))
        if not inside.all():
            k = int(np.flatnonzero(~inside)[0])
            raise TwinError(f"start pose {k} {start[k].tolist()} is not inside the "
                            f"{arena.width_m} x {arena.height_m} m arena by the radius {r} m")
        overlapping = np.flatnonzero(collisions.overlaps(start[None, :, :2], r)[0])
        if overlapping.size:
            raise TwinError(f"start poses {overlapping.tolist()} overlap (bodies of radius "
                            f"{r} m)")
        self.spec = spec
        self.arena = arena
        self._poses = start[None].copy()  # [1, N, 3]: the World's batch axis
        self._wheels = np.zeros((1, start.shape[0], 2))

    @property
    def count(self) -> int:
        """Number of bodies."""
        return int(self._poses.shape[1])

    @property
    def poses(self) -> NDArray[np.float64]:
        """``[N, 3]`` (x m, y m, heading rad in [-pi, pi)), a copy."""
        poses: NDArray[np.float64] = self._poses[0].copy()
        return poses

    @property
    def wheels(self) -> NDArray[np.float64]:
        """``[N, 2]`` wheel speeds the motors run (left, right rad/s), a copy."""
        wheels: NDArray[np.float64] = self._wheels[0].copy()
        return wheels

    def set_wheels(self, i: int, left_rad_s: float, right_rad_s: float) -> None:
        """Body ``i`` (0-based) runs these wheel speeds from now on; beyond the motors'
        limit they run at it (``RobotSpec.saturate``, as the arena applies commands)."""
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) \
                or not 0 <= i < self.count:
            raise TwinError(f"body {i!r}: expected an index 0 .. {self.count - 1}")
        for side, value in (("left", left_rad_s), ("right", right_rad_s)):
            if not math.isfinite(value):
                raise TwinError(f"body {i} {side} wheel speed {value!r} rad/s: expected a "
                                "finite number")
        self._wheels[0, i] = self.spec.saturate(np.array([left_rad_s, right_rad_s],
                                                         dtype=np.float64))

    def step(self, dt: float) -> None:
        """Move every body over ``dt`` seconds on its wheels' arc, then resolve contacts
        (bodies apart, inside the walls; a standing body is not pushed)."""
        if not math.isfinite(dt) or dt <= 0.0:
            raise TwinError(f"step dt {dt!r} s: expected a finite number > 0")
        wheels = self._wheels
        speed, rate = kinematics.body_velocity(wheels, self.spec)
        moved = kinematics.integrate(self._poses, speed, rate, dt)
        standing = (wheels[..., 0] == 0.0) & (wheels[..., 1] == 0.0)
        moved[..., :2] = collisions.resolve(self._poses[..., :2], moved[..., :2],
                                            self.spec.radius_m, self.arena.width_m,
                                            self.arena.height_m, fixed=standing)
        self._poses = moved
