"""PNG figures of one run in the style of the paper's Fig. 4, Fig. 6b-d and Fig. 7.

``trajectories.png``: every robot's path with heading arrows, goals, and the half-width
circle of each released repellent (Fig. 7). ``heatmap.png``: the screen's pheromone image at
one moment with the robots and their four colour sensors (Fig. 4).
``sensors_robot_I.png``: robot I's four colour-sensor readings and its wheel commands over
time, from a bag (Fig. 6b-d).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib
import numpy as np

from colcos_arena.sensors import sensor_points
from colcos_interfaces_py import names
from colcos_interfaces_py.spec import BLUE, DEFAULT_SPEC, RED
from colcos_interfaces_py.world import ArenaConfig
from colcos_view.run_source import RunView, releases_at, screen_at

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

if TYPE_CHECKING:  # a bag's trace; drawing needs no bag reader
    from colcos_view.bag_source import SensorTrace

HALF_WIDTH = math.sqrt(2.0 * math.log(2.0))  # half width at half maximum, in sigmas
ARROW_EVERY_S = 10.0
# Sensor j sits at Y+, X+, Y-, X- of the robot frame (spec.SENSOR_ANGLES_RAD); X+ is forward.
SENSOR_LABELS = ("sensor 0 (left)", "sensor 1 (front)", "sensor 2 (right)", "sensor 3 (back)")


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG (tight layout, 120 dpi, as the sweep's figures) and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _arena_axes(ax: Axes, arena: ArenaConfig) -> None:
    ax.add_patch(Rectangle((0, 0), arena.width_m, arena.height_m, fill=False, lw=1.5))
    ax.set_xlim(-0.02, arena.width_m + 0.02)
    ax.set_ylim(-0.02, arena.height_m + 0.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_trajectories(view: RunView, out: Path) -> Path:
    """Fig. 7 style: paths, heading arrows every 10 s, goals, repellent half-widths."""
    fig, ax = plt.subplots(figsize=(10, 6))
    _arena_axes(ax, view.arena)
    for g, (x, y) in enumerate(view.goals):
        ax.add_patch(Circle((x, y), view.attractive.sigma_x_m * HALF_WIDTH, color="tab:blue",
                            alpha=0.15))
        ax.plot(x, y, "+", color="tab:blue", ms=10)
        ax.annotate(f"goal {g}", (x, y), textcoords="offset points", xytext=(4, 4),
                    fontsize=7, color="tab:blue")
    poses, times = view.path.poses, view.path.times
    step = max(1, round(ARROW_EVERY_S / max(times[1] - times[0], 1e-9))) if \
        len(times) > 1 else 1
    colours = plt.get_cmap("tab10")
    xy, released = releases_at(view, -1)
    for i, name in enumerate(view.path.robots):
        c = colours(i % 10)
        ax.plot(poses[:, i, 0], poses[:, i, 1], "-", color=c, lw=0.8, label=name)
        ax.plot(poses[0, i, 0], poses[0, i, 1], "o", color=c, ms=5, mfc="none")
        rows = np.arange(0, len(times), step)
        ax.quiver(poses[rows, i, 0], poses[rows, i, 1], np.cos(poses[rows, i, 2]),
                  np.sin(poses[rows, i, 2]), color=c, scale=40, width=0.003)
        ax.add_patch(Circle((poses[-1, i, 0], poses[-1, i, 1]), DEFAULT_SPEC.radius_m, color=c,
                            alpha=0.8))
        if released[i] and view.repellent.enabled:
            ax.add_patch(Circle(xy[i], view.repellent.sigma_x_m * HALF_WIDTH, fill=False,
                                color="tab:red", ls="--", lw=1.2))
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_title(f"{view.title}: trajectories (o start, arrows every {ARROW_EVERY_S:.0f} s, "
                 "dashed: repellent half-width)", fontsize=9)
    return save(fig, out / "trajectories.png")


def heatmap_index(times: np.ndarray, at_s: float | None) -> int:
    """Trajectory row of the heat map: the first at or after ``at_s`` (default: the end)."""
    if at_s is None:
        return len(times) - 1
    return int(np.clip(np.searchsorted(times, at_s), 0, len(times) - 1))


def draw_heatmap(view: RunView, out: Path, at_s: float | None = None) -> Path:
    """Fig. 4 style: the screen image at ``at_s`` (default: the end) with robots and sensors."""
    times = view.path.times
    index = heatmap_index(times, at_s)
    fig, ax = plt.subplots(figsize=(10, 6))
    ax.imshow(screen_at(view, index), extent=(0, view.arena.width_m, 0, view.arena.height_m),
              interpolation="nearest")
    _arena_axes(ax, view.arena)
    poses = view.path.poses[index]
    sensors = sensor_points(poses[None], DEFAULT_SPEC)[0]
    for i, name in enumerate(view.path.robots):
        x, y, th = poses[i]
        ax.add_patch(Circle((x, y), DEFAULT_SPEC.radius_m, fill=False, color="white", lw=1.2))
        ax.plot([x, x + DEFAULT_SPEC.radius_m * math.cos(th)],
                [y, y + DEFAULT_SPEC.radius_m * math.sin(th)], "-", color="white", lw=1.2)
        ax.plot(sensors[i, :, 0], sensors[i, :, 1], ".", color="yellow", ms=3)
        ax.annotate(str(names.robot_index(name)), (x, y), color="white", fontsize=7,
                    ha="center", va="center")
    drawn = ", ".join(["blue attractive", "red repellent",
                       *(f"{s.channel.value} {s.name}" for s in view.species if s.enabled)])
    ax.set_title(f"{view.title}: screen at t = {times[index]:.1f} s ({drawn}; yellow: "
                 "colour sensors)", fontsize=9)
    return save(fig, out / "heatmap.png")


def draw_sensor_traces(trace: SensorTrace, title: str, out: Path) -> Path:
    """Fig. 6b-d style: one robot's attractive (blue) and repellent (red) level under each
    of its four colour sensors, and its wheel commands, over time."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    colours = plt.get_cmap("tab10")
    for ax, channel, what in ((axes[0], BLUE, "attractive (blue)"),
                              (axes[1], RED, "repellent (red)")):
        for j, label in enumerate(SENSOR_LABELS):
            ax.plot(trace.times, trace.levels[:, j, channel], "-", color=colours(j), lw=0.9,
                    label=label)
        ax.set_ylabel(f"{what} level")
        ax.legend(loc="upper left", fontsize=7, ncol=4)
    for k, (wheel, c) in enumerate((("left", "tab:green"), ("right", "tab:purple"))):
        axes[2].step(trace.command_times, trace.commands[:, k], where="post", color=c,
                     lw=0.9, label=f"{wheel} wheel")
    axes[2].set_ylabel("wheel command (rad/s)")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(loc="upper left", fontsize=7, ncol=2)
    if trace.release_time_s is not None:
        for ax in axes:
            ax.axvline(trace.release_time_s, color="black", ls="--", lw=0.8)
    axes[0].set_title(f"{title}: {trace.robot}'s colour sensors and wheel commands "
                      f"({trace.times.size} readings, {trace.command_times.size} commands"
                      + ("; dashed: release" if trace.release_time_s is not None else "")
                      + ")", fontsize=9)
    return save(fig, out / f"sensors_{trace.robot}.png")
