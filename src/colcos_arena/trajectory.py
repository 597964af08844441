"""trajectory.csv: every robot's tracked pose at every control step of one trial.

One row per robot and step: ``time_s, robot, x_m, y_m, heading_rad, released`` (released
is 1 once the robot's repellent is on the screen). The arena node writes it next to
result.json; ``colcos-plot`` reads it. The batch engine's recorded trajectory converts to
the same table (``from_batch``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from colcos_interfaces_py.names import robot_index, robot_name

FILE = "trajectory.csv"
COLUMNS = ("time_s", "robot", "x_m", "y_m", "heading_rad", "released")


@dataclass
class Trajectory:
    """Poses ``[T, N, 3]`` and released flags ``[T, N]`` at times ``[T]`` (s)."""

    times: np.ndarray
    poses: np.ndarray
    released: np.ndarray

    @property
    def robots(self) -> list[str]:
        return [robot_name(i + 1) for i in range(self.poses.shape[1])]


class PoseLog:
    """One trial's poses, logged step by step (the arena node's side)."""

    def __init__(self) -> None:
        self._times: list[float] = []
        self._poses: list[np.ndarray] = []
        self._released: list[np.ndarray] = []

    def add(self, time_s: float, poses: np.ndarray, released: np.ndarray) -> None:
        """Poses ``[N, 3]`` and released flags ``[N]`` at ``time_s`` (a second call for the
        same time replaces the first: releases during a step show in its final row)."""
        if self._times and self._times[-1] == time_s:
            self._times.pop()
            self._poses.pop()
            self._released.pop()
        self._times.append(time_s)
        self._poses.append(np.array(poses, dtype=np.float64))
        self._released.append(np.array(released, dtype=bool))

    def trajectory(self) -> Trajectory:
        return Trajectory(np.array(self._times), np.array(self._poses),
                          np.array(self._released))


def from_batch(trajectory: np.ndarray, released_steps: np.ndarray, dt: float,
               trial: int = 0) -> Trajectory:
    """A batch run's record (``[T, B, N, 3]`` poses, release steps ``[B, N]``) as one trial's."""
    steps = np.arange(trajectory.shape[0])
    rel = released_steps[trial]
    return Trajectory(steps * dt, trajectory[:, trial],
                      (rel[None, :] >= 0) & (steps[:, None] >= rel[None, :]))


def write(trajectory: Trajectory, out_dir: Path) -> Path:
    """Write trajectory.csv atomically into ``out_dir``; returns its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / FILE
    tmp = path.with_suffix(".csv.tmp")
    names = trajectory.robots
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        out = csv.writer(f)
        out.writerow(COLUMNS)
        for t, poses, released in zip(trajectory.times, trajectory.poses, trajectory.released):
            for name, (x, y, th), rel in zip(names, poses, released):
                out.writerow((repr(round(float(t), 9)), name, repr(float(x)), repr(float(y)),
                              repr(float(th)), int(rel)))
    tmp.replace(path)
    return path


def read(path: Path) -> Trajectory:
    """Read a trajectory.csv (or the run directory holding one)."""
    path = Path(path)
    if path.is_dir():
        path = path / FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no trajectory record (the arena writes {FILE} "
                                "into the run directory)")
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise ValueError(f"{path}: columns {reader.fieldnames}, expected {list(COLUMNS)}")
        rows = list(reader)
    for line, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise ValueError(f"{path}, line {line}: {len(COLUMNS)} fields expected "
                             f"({', '.join(COLUMNS)})")
    if not rows:
        raise ValueError(f"{path}: no rows")
    robots = sorted({robot_index(r["robot"]) for r in rows})
    n = len(robots)
    if robots != list(range(1, n + 1)):
        raise ValueError(f"{path}: robots {robots}, expected 1..{n}")
    if len(rows) % n:
        raise ValueError(f"{path}: {len(rows)} rows is not a whole number of steps of {n} robots")
    table = np.array([[float(r["time_s"]), robot_index(r["robot"]) - 1, float(r["x_m"]),
                       float(r["y_m"]), float(r["heading_rad"]), float(r["released"])]
                      for r in rows]).reshape(-1, n, 6)
    if not (table[:, :, 1] == np.arange(n)).all():
        raise ValueError(f"{path}: each step must list robot_1..robot_{n} in order")
    return Trajectory(table[:, 0, 0], table[:, :, 2:5], table[:, :, 5] > 0.5)
