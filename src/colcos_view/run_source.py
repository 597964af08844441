"""A run as its figures see it: the world of its result.json, every robot's path, the screen.

A run directory (written by the arena) holds ``result.json`` and ``trajectory.csv``; its
screen at a trajectory row is rendered by the World's renderer from the goals and the
releases made by then. A bag's view (``bag_source``) carries the recorded images instead.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from colcos_arena import pheromones
from colcos_arena import result as result_file
from colcos_arena import trajectory as trajectory_file
from colcos_arena.result import RobotResult, TrialRecord
from colcos_arena.screen import render_layers
from colcos_arena.trajectory import Trajectory
from colcos_interfaces_py.world import (
    ArenaConfig,
    PheromoneConfig,
    SpeciesConfig,
    TrialConfig,
    WorldConfig,
)


@dataclass(frozen=True)
class Screens:
    """Recorded screen images: stamps ``[K]`` (s, ascending) and the images ``[H, W, 3]``."""

    times: np.ndarray
    images: tuple[np.ndarray, ...]

    def at(self, time_s: float) -> np.ndarray:
        """The image on the screen at ``time_s``: the last one published by then."""
        k = int(np.searchsorted(self.times, time_s, side="right")) - 1
        return self.images[max(k, 0)]


@dataclass(frozen=True)
class RobotEvents:
    """When a robot stopped, released, was lost and rejoined (s; None: never), its goal and
    whether it answered at the end: its entry of result.json."""

    stop_s: float | None = None
    release_s: float | None = None
    lost_s: float | None = None
    rejoined_s: float | None = None
    goal: int | None = None
    responsive: bool = True

    @classmethod
    def of(cls, robot: RobotResult, record: TrialRecord) -> RobotEvents:
        """A robot's events in result.json's seconds."""
        s = record.seconds
        return cls(s(robot.stop_step), s(robot.release_step), s(robot.lost_step),
                   s(robot.rejoin_step), robot.goal, robot.responsive)


@dataclass(frozen=True)
class RunView:
    """What the figures need of a run: the world's geometry and every robot's path.

    ``screens`` holds a bag's recorded images; without them (a run directory) the heat map
    renders the screen from the goals and the releases.
    """

    arena: ArenaConfig
    attractive: PheromoneConfig
    repellent: PheromoneConfig
    goals: np.ndarray  # [G, 2]
    path: Trajectory
    title: str
    screens: Screens | None = None
    species: tuple[SpeciesConfig, ...] = ()  # further species (result.json)
    control_period_s: float = 0.2
    image_period_s: float = 1.0
    release_steps: tuple[int | None, ...] = ()  # each robot's release step (result.json)
    events: tuple[RobotEvents, ...] = ()  # each robot's events (result.json)

    @property
    def release_s(self) -> tuple[float | None, ...]:
        """Each robot's release time (s) as result.json writes it; None: never."""
        return tuple(result_file.seconds(k, self.control_period_s) for k in self.release_steps)

    @property
    def world(self) -> WorldConfig:
        """The world's pheromones and timing (what rendering its screen needs)."""
        return WorldConfig(arena=self.arena, attractive=self.attractive,
                           repellent=self.repellent, species=self.species,
                           trial=TrialConfig(control_rate_hz=1.0 / self.control_period_s,
                                             image_period_s=self.image_period_s))


def read_record(run_dir: Path, hint: str = "") -> TrialRecord:
    """A run directory's ``result.json`` (:func:`colcos_arena.result.load`).

    Raises:
        FileNotFoundError: no result.json (``hint`` says what to give instead).
        ValueError: it is not a result.json record (a ResultError naming the field) or not
            JSON.
    """
    result_path = run_dir / "result.json"
    if not result_path.is_file():
        raise FileNotFoundError(f"{run_dir}: no result.json ({hint or 'not a run directory?'})")
    try:
        return result_file.load(result_path)  # ResultError, a ValueError, names the field
    except json.JSONDecodeError as err:
        raise ValueError(f"{result_path}: {err}") from err


def run_title(record: TrialRecord) -> str:
    """The figures' title of a result.json record: seed, robots, outcome, T_f."""
    outcome = "success" if record.success else "failure"
    t_f = record.finishing_time_s
    return (f"seed {record.seed}, {len(record.robots)} robots: {outcome}"
            + (f", T_f = {t_f:.1f} s" if t_f is not None else ""))


def view_of(record: TrialRecord, path: Trajectory, title: str,
            screens: Screens | None = None) -> RunView:
    """The view of a result.json record with the robots' ``path``."""
    return RunView(record.arena, record.attractive, record.repellent,
                   np.array([g.position for g in record.goals], dtype=np.float64),
                   path, title, screens, record.species, record.control_period_s,
                   record.image_period_s, tuple(r.release_step for r in record.robots),
                   tuple(RobotEvents.of(r, record) for r in record.robots))


def load_run(run_dir: Path) -> RunView:
    """Read a run directory (result.json + trajectory.csv)."""
    run_dir = Path(run_dir)
    hint = (f"a bag directory: use colcos-plot --bag {run_dir}"
            if (run_dir / "metadata.yaml").is_file() else "")
    record = read_record(run_dir, hint)
    return view_of(record, trajectory_file.read(run_dir), run_title(record))


def releases_at(view: RunView, index: int) -> tuple[np.ndarray, np.ndarray]:
    """(release positions ``[N, 2]``, active ``[N]``) at trajectory row ``index``.

    A released robot stands still, so its repellent lies where it stood when released.
    """
    released = view.path.released[index]
    first = np.argmax(view.path.released, axis=0)  # first row released, per robot
    xy = view.path.poses[first, np.arange(released.size), :2]
    return xy, released


def screen_key(view: RunView, index: int) -> tuple[int, bytes, int]:
    """What the screen at trajectory row ``index`` depends on: rows with equal keys show the
    same image (the recorded image shown; else the releases made and, in an evolving world,
    the image period)."""
    if view.screens is not None:
        t = float(view.path.times[index])
        return int(np.searchsorted(view.screens.times, t, side="right")), b"", 0
    world = view.world
    epoch = pheromones.image_epoch(world, float(view.path.times[index])) \
        if pheromones.evolving(world) else 0
    return -1, view.path.released[index].tobytes(), epoch


def screen_at(view: RunView, index: int) -> np.ndarray:
    """The screen image at trajectory row ``index``: recorded (a bag) or rendered."""
    if view.screens is not None:
        return view.screens.at(float(view.path.times[index]))
    xy, active = releases_at(view, index)
    world = view.world
    dt = world.dt
    if len(view.release_steps) == active.size:  # when each was made (the arena's record)
        made = np.array([0 if k is None else k for k in view.release_steps], dtype=np.int64)
    else:  # no record: the first row that shows it (the node records a release a row late)
        made = np.rint(view.path.times[np.argmax(view.path.released, axis=0)] / dt
                       ).astype(np.int64)
    steps = np.where(active, made, -1)
    layers = pheromones.layers(world, view.goals[None], xy[None], active[None],
                               (steps * dt)[None])
    step = round(float(view.path.times[index]) / dt)
    shown = pheromones.image_steps(world, step, steps[None])[0] * dt  # what the screen showed
    return render_layers(layers, float(shown), view.arena)
