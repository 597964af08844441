"""What a view of a deployment draws at one moment: the scene model.

Built from a run as its figures see it (``run_view.RunView``: a run directory or a bag with
the run's result.json): the arena's outline, the goals with their occupants, every robot's
body, heading, sensor points, trail and state, the sim time, the released count and the
screen image. Every drawn view (the video, the figures' overlays) takes its things from here,
so they agree.

A robot's state at time t comes from its events in result.json: ``unresponsive`` from when
the arena marked it so until it rejoined, ``released`` from its release, ``stopped`` from the
start of its last stop (a robot that stops for good), ``moving`` otherwise. The controller's
own mode (wandering, guided) is not on any topic, so no view shows it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from colcos_arena.sensors import sensor_points
from colcos_experiments.run_view import RobotEvents, RunView, screen_at
from colcos_interfaces_py.spec import DEFAULT_SPEC, RobotSpec
from colcos_interfaces_py.world import ArenaConfig

MOVING, STOPPED, RELEASED, UNRESPONSIVE = "moving", "stopped", "released", "unresponsive"
STATES = (MOVING, STOPPED, RELEASED, UNRESPONSIVE)
TRAIL_S = 20.0  # how far back a robot's trail reaches (sim time)


@dataclass(frozen=True)
class GoalScene:
    position: np.ndarray  # [2] m
    occupant: str | None  # the released robot holding it, if any


@dataclass(frozen=True)
class RobotScene:
    name: str
    pose: np.ndarray  # [3] x, y (m), heading (rad)
    sensors: np.ndarray  # [4, 2] the colour sensors' positions (m)
    trail: np.ndarray  # [K, 2] its positions over the last TRAIL_S, oldest first, K >= 1
    state: str  # one of STATES


@dataclass(frozen=True)
class Scene:
    time_s: float
    arena: ArenaConfig
    goals: tuple[GoalScene, ...]
    robots: tuple[RobotScene, ...]
    robot_radius_m: float
    image: np.ndarray | None  # [H, W, 3] uint8 screen, row 0 the arena's far edge

    @property
    def released(self) -> int:
        return sum(r.state == RELEASED for r in self.robots)


def state_at(events: RobotEvents, time_s: float, released: bool) -> str:
    """A robot's state at ``time_s`` from its events; ``released`` is the trajectory's flag
    (what a view without events has)."""
    def since(t: float | None) -> bool:
        return t is not None and t <= time_s + 1e-9
    lost, back = events.lost_s, events.rejoined_s
    if lost is not None and since(lost) and not (back is not None and since(back)
                                                 and back >= lost):
        return UNRESPONSIVE
    if released or since(events.release_s):
        return RELEASED
    if since(events.stop_s):
        return STOPPED
    return MOVING


def _occupants(view: RunView, robots: tuple[RobotScene, ...]) -> list[str | None]:
    """Per goal, the released robot holding it: its referee goal (result.json), else the
    nearest goal."""
    occupant: list[str | None] = [None] * len(view.goals)
    for i, robot in enumerate(robots):
        if robot.state != RELEASED or not len(view.goals):
            continue
        goal = view.events[i].goal if i < len(view.events) else None
        if goal is None:
            goal = int(np.argmin(np.hypot(*(view.goals - robot.pose[:2]).T)))
        if occupant[goal] is None:
            occupant[goal] = robot.name
    return occupant


def scene_at(view: RunView, index: int, spec: RobotSpec = DEFAULT_SPEC, image: bool = True,
             trail_s: float = TRAIL_S) -> Scene:
    """The scene at trajectory row ``index`` (the screen image too, unless ``image`` is
    False)."""
    path = view.path
    t = float(path.times[index])
    first = int(np.searchsorted(path.times, t - trail_s, side="left"))
    robots = []
    for i, name in enumerate(path.robots):
        pose = path.poses[index, i]
        events = view.events[i] if i < len(view.events) else RobotEvents()
        robots.append(RobotScene(name, pose.copy(), sensor_points(pose, spec),
                                 path.poses[first:index + 1, i, :2].copy(),
                                 state_at(events, t, bool(path.released[index, i]))))
    scene_robots = tuple(robots)
    goals = tuple(GoalScene(g.copy(), o) for g, o in zip(view.goals,
                                                         _occupants(view, scene_robots)))
    return Scene(t, view.arena, goals, scene_robots, spec.radius_m,
                 screen_at(view, index) if image else None)
