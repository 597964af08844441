"""A run, logged for Rerun's viewer from the scene model: a ``sim_time`` timeline to scrub.

Entities, all in the screen's pixel frame so that they lie on the image (row 0 the arena's
far edge):

- ``/arena/screen``: the screen image, logged whenever it changes (JPEG);
- ``/arena/goals``: the goals, blue while free, green once held;
- ``/arena/robots``: every robot's body (radius to scale, coloured by state),
  ``/arena/headings`` their headings, ``/arena/sensors`` the colour sensors, and
  ``/arena/trails/robot_i`` the trails; ``/arena/labels/robots`` the robots' names below
  them and ``/arena/labels/goals`` the goals' names above them;
- ``/series/released``: how many robots have released; ``/log``: every state change.

A bag adds one robot's four colour sensors (blue and red levels) and wheel commands as time
series (``/series/robot_i/sensors/...``, ``/series/robot_i/wheels/...``). One moment's scene
is logged by :func:`log_scene`, which a finished run (:func:`log_run`) and a running
deployment (``colcos_view.rerun_live``) share, so both views draw the same entities; the
live view logs every robot's wheel commands (and, if asked, its sensors) as they come.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from colcos_interfaces_py import names
from colcos_interfaces_py.screen import arena_to_screen
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_robot import controller
from colcos_view import optional
from colcos_view.run_source import RunView, screen_key
from colcos_view.scene import FREE_GOAL_RGB, HELD_GOAL_RGB, STATE_RGB, Scene, scene_at

if TYPE_CHECKING:
    from colcos_view.bag_source import SensorTrace

APPLICATION = "colcos"
TIMELINE = "sim_time"
JPEG_QUALITY = 90
# Robot radii from a marker's centre to its label's anchor, which the viewer draws the label's
# box below: a robot's name below it, a goal's name above it, neither box on a marker.
ROBOT_LABEL_BELOW, GOAL_LABEL_ABOVE = 2.5, 5.0
SERIES_PARTS = ("sensors", "wheels")  # a robot's time series (/series/robot_i/<part>)


def rerun_sdk() -> Any:
    """The ``rerun`` module (MissingDependencyError with how to install it if it is
    missing)."""
    return optional.require("rerun", optional.RERUN)


def blueprint(robots: Sequence[int] = (), parts: Sequence[str] = SERIES_PARTS) -> Any:
    """The layout: the arena beside the time series (the released count; the ``parts`` of
    each of ``robots``, one tab a robot when several) and the state log (explicit, since the
    default layout hides sibling entities)."""
    import rerun.blueprint as rrb

    per_robot = [[rrb.TimeSeriesView(origin=f"/series/robot_{i}/{part}",
                                     name=f"robot_{i} {part}") for part in parts]
                 for i in robots]
    series: list[Any] = [rrb.TimeSeriesView(origin="/series/released", name="released")]
    if len(per_robot) == 1:
        series += per_robot[0]
    elif per_robot:
        series.append(rrb.Tabs(*(rrb.Vertical(*views, name=f"robot_{i}")
                                 for i, views in zip(robots, per_robot))))
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial2DView(origin="/arena", name="arena"),
        rrb.Vertical(*series, rrb.TextLogView(origin="/log", name="states")),
        column_shares=[3, 2]))


def log_run(view: RunView, rrd: Path, trace: SensorTrace | None = None) -> int:
    """Write the run to ``rrd``; returns the number of trajectory rows logged."""
    rr = rerun_sdk()
    rec = rr.RecordingStream(APPLICATION)
    rec.save(str(rrd), default_blueprint=blueprint(
        () if trace is None else (names.robot_index(trace.robot),)))
    shown: tuple[int, bytes, int] | None = None
    states: dict[str, str] = {}
    for index, t in enumerate(view.path.times):
        rec.set_time(TIMELINE, duration=float(t))
        key = screen_key(view, index)
        scene = scene_at(view, index, image=key != shown)
        if scene.image is not None:
            shown = key
        states = log_scene(rec, rr, scene, states)
    if trace is not None:
        _log_trace(rec, rr, trace)
    rec.flush()
    rec.disconnect()
    return len(view.path.times)


def log_scene(rec: Any, rr: Any, scene: Scene, states: Mapping[str, str]) -> dict[str, str]:
    """Log ``scene`` at ``rec``'s current time: the screen (when ``scene.image`` is given), the
    robots, their labels, headings, sensors and trails, the goals with their labels, the
    released count, and in ``/log`` each robot whose state differs from ``states`` (name:
    state; a robot not in it logs its first state). Returns the robots' states now."""
    arena = scene.arena
    metre_px = arena.pixels_x / arena.width_m
    if scene.image is not None:
        rec.log("/arena/screen", rr.Image(scene.image).compress(jpeg_quality=JPEG_QUALITY))
    robots = scene.robots
    centres = arena_to_screen(np.array([r.pose[:2] for r in robots]).reshape(-1, 2), arena)
    colours = [STATE_RGB[r.state] for r in robots]
    radius_px = scene.robot_radius_m * metre_px
    rec.log("/arena/robots", rr.Points2D(centres, radii=radius_px, colors=colours))
    # Names beside the markers, not on them: the viewer draws a label's box at its point.
    rec.log("/arena/labels/robots", rr.Points2D(
        centres + [0.0, ROBOT_LABEL_BELOW * radius_px], radii=0.5, colors=colours,
        labels=[r.name for r in robots], show_labels=True))
    heading = np.array([[np.cos(r.pose[2]), -np.sin(r.pose[2])] for r in robots]).reshape(-1, 2)
    rec.log("/arena/headings", rr.Arrows2D(
        origins=centres, vectors=heading * 1.6 * scene.robot_radius_m * metre_px,
        colors=colours))
    rec.log("/arena/sensors", rr.Points2D(
        arena_to_screen(np.array([r.sensors for r in robots]).reshape(-1, 2), arena),
        radii=1.5, colors=(0, 0, 0)))
    for r in robots:
        rec.log(f"/arena/trails/{r.name}", rr.LineStrips2D(
            [arena_to_screen(r.trail, arena)], colors=STATE_RGB[r.state]))
    goals = arena_to_screen(np.array([g.position for g in scene.goals]).reshape(-1, 2), arena)
    goal_colours = [HELD_GOAL_RGB if g.occupant else FREE_GOAL_RGB for g in scene.goals]
    rec.log("/arena/goals", rr.Points2D(
        goals, radii=(scene.robot_radius_m + 0.005) * metre_px, colors=goal_colours))
    rec.log("/arena/labels/goals", rr.Points2D(
        goals - [0.0, GOAL_LABEL_ABOVE * radius_px], radii=0.5, colors=goal_colours,
        labels=[f"goal {k}" for k in range(len(scene.goals))],
        show_labels=True))
    rec.log("/series/released", rr.Scalars(float(scene.released)))
    for r in robots:
        if r.state != states.get(r.name):
            rec.log("/log", rr.TextLog(f"{r.name}: {r.state}", level="INFO"))
    return {**states, **{r.name: r.state for r in robots}}


def log_levels(rec: Any, rr: Any, robot: str, times: np.ndarray, levels: np.ndarray
               ) -> None:
    """A robot's colour sensors as time series: the blue and red levels ``levels[T, 4, 3]``
    (0-255 screen scale, R, G, B) of each sensor at ``times[T]`` (``sim_time``: seconds, or
    ``timedelta64``)."""
    base = f"/series/robot_{names.robot_index(robot)}"
    column = rr.TimeColumn(TIMELINE, duration=times)
    for j in range(levels.shape[1]):
        for channel, name in ((2, "blue"), (0, "red")):
            rec.send_columns(f"{base}/sensors/{j}_{name}", indexes=[column],
                             columns=rr.Scalars.columns(scalars=levels[:, j, channel]))


def log_counts(rec: Any, rr: Any, robot: str, times: np.ndarray, counts: np.ndarray
               ) -> None:
    """:func:`log_levels` of raw colour-sensor counts ``[T, 4, 4]``, turned into levels as
    the robot does (``controller.perceive``)."""
    log_levels(rec, rr, robot, times, controller.perceive(counts, DEFAULT_SPEC))


def log_commands(rec: Any, rr: Any, robot: str, times: np.ndarray, commands: np.ndarray
                 ) -> None:
    """A robot's wheel commands ``commands[C, 2]`` (left, right, rad/s) at ``times[C]``
    (``sim_time``: seconds, or ``timedelta64``)."""
    stamps = rr.TimeColumn(TIMELINE, duration=times)
    base = f"/series/robot_{names.robot_index(robot)}"
    for k, side in enumerate(("left", "right")):
        rec.send_columns(f"{base}/wheels/{side}", indexes=[stamps],
                         columns=rr.Scalars.columns(scalars=commands[:, k]))


def _log_trace(rec: Any, rr: Any, trace: SensorTrace) -> None:
    """One robot's colour sensors (blue and red levels) and wheel commands, as columns."""
    log_levels(rec, rr, trace.robot, trace.times, trace.levels)
    log_commands(rec, rr, trace.robot, trace.command_times, trace.commands)


__all__: Sequence[str] = ("blueprint", "log_commands", "log_counts", "log_levels",
                          "log_run", "log_scene", "rerun_sdk")
