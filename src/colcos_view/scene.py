"""What a view of a deployment draws at one moment: the scene model.

Built from a run as its figures see it (``run_source.RunView``: a run directory or a bag with
the run's result.json): the arena's outline, the goals with their occupants, every robot's
body, heading, sensor points, trail and state, the sim time, the released count and the
screen image. Every drawn view (the video, the figures' overlays) takes its things from here,
so they agree. A running deployment's scene comes from its messages (``LiveScene``).

A robot's state at time t comes from its events in result.json: ``unresponsive`` from when
the arena marked it so until it rejoined, ``released`` from its release, ``stopped`` from the
start of its last stop (a robot that stops for good), ``moving`` otherwise. The controller's
own mode (wandering, guided) is not on any topic, so no view shows it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from colcos_arena.sensors import sensor_points
from colcos_interfaces_py import names, status_format
from colcos_interfaces_py.spec import DEFAULT_SPEC, RobotSpec
from colcos_interfaces_py.world import ArenaConfig
from colcos_view.run_source import RobotEvents, RunView, screen_at

MOVING, STOPPED, RELEASED, UNRESPONSIVE = "moving", "stopped", "released", "unresponsive"
LOST = "lost"  # rig mode: no tracked pose (a live view only: result.json has no such event)
STATES = (MOVING, STOPPED, RELEASED, UNRESPONSIVE, LOST)
# Every view's colours (RGB): a robot's by its state, a goal's free or held (the screen is
# blue and red on black).
STATE_RGB = {MOVING: (255, 255, 255), STOPPED: (255, 230, 0), RELEASED: (0, 220, 0),
             UNRESPONSIVE: (140, 140, 140), LOST: (255, 0, 255)}
FREE_GOAL_RGB, HELD_GOAL_RGB = (0, 200, 255), (0, 220, 0)
TRAIL_S = 20.0  # how far back a robot's trail reaches (sim time)
TRAIL_STEP_S = 0.2  # a live trail's spacing (sim time)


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


class LiveScene:
    """The scene of a running deployment, from its messages as they arrive (no ROS here: a
    viewer decodes them and hands over the values).

    Each robot's trail keeps its poses of the last ``trail_s``, one per ``trail_step_s``
    (and the latest; a viewer of a fast run gets many poses a second); its state comes from
    ``/arena/status`` (``done_robots``, ``unresponsive_robots``, rig mode's ``lost``) and its
    wheel commands: ``released`` when done with the repellent on, ``stopped`` when done in the
    ablation or when its last command is zero, ``unresponsive`` or ``lost`` as the arena says,
    ``moving`` otherwise. Goals come from the world (``goals``); ``assigned_goals`` says who
    holds which. A list entry that is not of its format (``status_format``) is left out and
    counted (``refused``); an assignment to a goal the world does not have is left out.
    """

    def __init__(self, arena: ArenaConfig, goals: np.ndarray, *, repellent: bool = True,
                 spec: RobotSpec = DEFAULT_SPEC, trail_s: float = TRAIL_S,
                 trail_step_s: float = TRAIL_STEP_S) -> None:
        self.arena = arena
        self.goals = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
        self.repellent = repellent
        self.spec = spec
        self.trail_s = trail_s
        self.trail_step_s = trail_step_s
        self.time_s = 0.0
        self.poses: dict[str, np.ndarray] = {}
        self.trails: dict[str, deque[tuple[float, float, float]]] = {}
        self.still: set[str] = set()  # robots whose last wheel command is zero
        self.lists: dict[str, tuple[str, ...]] = {}  # status key: its robots
        self.holders: dict[int, str] = {}  # goal: the robot holding it
        self.refused = 0  # status list entries not of their format, so far
        self.image: np.ndarray | None = None

    def pose(self, robot: str, time_s: float, pose: tuple[float, float, float]) -> None:
        """A tracked pose of ``robot`` at ``time_s``."""
        self.time_s = max(self.time_s, time_s)
        self.poses[robot] = np.array(pose, dtype=np.float64)
        trail = self.trails.setdefault(robot, deque())
        if trail and time_s < trail[-1][0] + self.trail_step_s - 1e-9:
            trail[-1] = (trail[-1][0], pose[0], pose[1])  # the latest pose ends the trail
        else:
            trail.append((time_s, pose[0], pose[1]))
        while trail and trail[0][0] < self.time_s - self.trail_s - 1e-9:
            trail.popleft()

    def command(self, robot: str, left_rad_s: float, right_rad_s: float) -> None:
        """A wheel command of ``robot``."""
        if left_rad_s == 0.0 and right_rad_s == 0.0:
            self.still.add(robot)
        else:
            self.still.discard(robot)

    def set_status(self, values: Mapping[str, str]) -> None:
        """The key-values of ``/arena/status``."""
        self.lists = {}
        for key in (names.STATUS_UNRESPONSIVE_ROBOTS, names.STATUS_LOST,
                    names.STATUS_DONE_ROBOTS):
            robots = status_format.parse_robots(values.get(key, ""))
            self.lists[key] = robots.values
            self.refused += len(robots.refused)
        assigned = status_format.parse_goal_assignments(
            values.get(names.STATUS_ASSIGNED_GOALS, ""))
        self.holders = {}
        for robot, goal in assigned.values:
            if goal < len(self.goals):
                self.holders.setdefault(goal, robot)
        self.refused += len(assigned.refused)

    def set_image(self, image: np.ndarray) -> None:
        """The screen image (``[H, W, 3]`` uint8)."""
        self.image = image

    def state(self, robot: str) -> str:
        if robot in self.lists.get(names.STATUS_UNRESPONSIVE_ROBOTS, ()):
            return UNRESPONSIVE
        if robot in self.lists.get(names.STATUS_LOST, ()):
            return LOST
        if robot in self.lists.get(names.STATUS_DONE_ROBOTS, ()):
            return RELEASED if self.repellent else STOPPED
        return STOPPED if robot in self.still else MOVING

    def scene(self) -> Scene:
        """What to draw now."""
        robots = []
        for name in sorted(self.poses, key=names.robot_index):
            pose = self.poses[name]
            trail = np.array([p[1:] for p in self.trails[name]], dtype=np.float64)
            robots.append(RobotScene(name, pose.copy(), sensor_points(pose, self.spec),
                                     trail.reshape(-1, 2), self.state(name)))
        goals = tuple(GoalScene(g.copy(), self.holders.get(k))
                      for k, g in enumerate(self.goals))
        return Scene(self.time_s, self.arena, goals, tuple(robots), self.spec.radius_m,
                     self.image)
