"""colcos-plot: figures of one run in the style of the paper's Fig. 4 and Fig. 7.

    colcos-plot RUN_DIR [-o OUT_DIR] [--at SECONDS]

From a run directory's ``result.json`` and ``trajectory.csv`` (written by the arena) it
draws ``trajectories.png`` (every robot's path with heading arrows, goals, and the
half-width circle of each released repellent, as Fig. 7) and ``heatmap.png`` (the screen's
pheromone image at one moment with the robots and their four colour sensors, as Fig. 4).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

from colcos_arena import trajectory as trajectory_file
from colcos_arena.config import ArenaConfig, PheromoneConfig
from colcos_arena.screen import render
from colcos_arena.sensors import sensor_points
from colcos_arena.trajectory import Trajectory
from colcos_experiments.figures import save
from colcos_interfaces_py.settings import from_mapping
from colcos_interfaces_py.spec import DEFAULT_SPEC

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

HALF_WIDTH = math.sqrt(2.0 * math.log(2.0))  # half width at half maximum, in sigmas
ARROW_EVERY_S = 10.0


@dataclass(frozen=True)
class RunView:
    """What the figures need of a run: the world's geometry and every robot's path."""

    arena: ArenaConfig
    attractive: PheromoneConfig
    repellent: PheromoneConfig
    goals: np.ndarray  # [G, 2]
    path: Trajectory
    title: str


def load_run(run_dir: Path) -> RunView:
    """Read a run directory (result.json + trajectory.csv)."""
    run_dir = Path(run_dir)
    result_path = run_dir / "result.json"
    if not result_path.is_file():
        raise FileNotFoundError(f"{run_dir}: no result.json (not a run directory?)")
    record = json.loads(result_path.read_text(encoding="utf-8"))
    for key in ("arena", "pheromones", "goals"):
        if key not in record:
            raise ValueError(f"{result_path}: no {key!r} (written by an older colcos?)")
    path = trajectory_file.read(run_dir)
    outcome = "success" if record["success"] else "failure"
    t_f = record.get("finishing_time_s")
    title = (f"seed {record['seed']}, {len(record['robots'])} robots: {outcome}"
             + (f", T_f = {t_f:.1f} s" if t_f is not None else ""))
    return RunView(from_mapping(ArenaConfig, record["arena"], "arena"),
                   from_mapping(PheromoneConfig, record["pheromones"]["attractive"],
                                "pheromones.attractive"),
                   from_mapping(PheromoneConfig, record["pheromones"]["repellent"],
                                "pheromones.repellent"),
                   np.array([g["position"] for g in record["goals"]], dtype=np.float64),
                   path, title)


def releases_at(view: RunView, index: int) -> tuple[np.ndarray, np.ndarray]:
    """(release positions ``[N, 2]``, active ``[N]``) at trajectory row ``index``.

    A released robot stands still, so its repellent lies where it stood when released.
    """
    released = view.path.released[index]
    first = np.argmax(view.path.released, axis=0)  # first row released, per robot
    xy = view.path.poses[first, np.arange(released.size), :2]
    return xy, released


def _arena_axes(ax: Any, arena: ArenaConfig) -> None:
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
    step = max(1, int(round(ARROW_EVERY_S / max(times[1] - times[0], 1e-9)))) if \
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
        ax.add_patch(Circle(poses[-1, i, :2], DEFAULT_SPEC.radius_m, color=c, alpha=0.8))
        if released[i] and view.repellent.enabled:
            ax.add_patch(Circle(xy[i], view.repellent.sigma_x_m * HALF_WIDTH, fill=False,
                                color="tab:red", ls="--", lw=1.2))
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_title(f"{view.title}: trajectories (o start, arrows every {ARROW_EVERY_S:.0f} s, "
                 "dashed: repellent half-width)", fontsize=9)
    return save(fig, out / "trajectories.png")


def draw_heatmap(view: RunView, out: Path, at_s: float | None = None) -> Path:
    """Fig. 4 style: the screen image at ``at_s`` (default: the end) with robots and sensors."""
    times = view.path.times
    index = len(times) - 1 if at_s is None else int(np.clip(np.searchsorted(times, at_s),
                                                             0, len(times) - 1))
    xy, active = releases_at(view, index)
    image = render(view.goals, xy, active, view.attractive, view.repellent, view.arena)
    fig, ax = plt.subplots(figsize=(10, 6))
    ax.imshow(image, extent=(0, view.arena.width_m, 0, view.arena.height_m),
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
        ax.annotate(name.replace("robot_", ""), (x, y), color="white", fontsize=7,
                    ha="center", va="center")
    ax.set_title(f"{view.title}: screen at t = {times[index]:.1f} s (blue attractive, "
                 "red repellent; yellow: colour sensors)", fontsize=9)
    return save(fig, out / "heatmap.png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="colcos-plot", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="run directory (result.json, trajectory.csv)")
    parser.add_argument("-o", "--out", type=Path, help="where to write the PNGs "
                        "(default: the run directory)")
    parser.add_argument("--at", type=float, help="heat map time in s (default: the end)")
    args = parser.parse_args(argv)
    try:
        view = load_run(args.run_dir)
    except (OSError, ValueError) as err:
        print(f"colcos-plot: {err}", file=sys.stderr)
        return 2
    out = args.out or args.run_dir
    out.mkdir(parents=True, exist_ok=True)
    for path in (draw_trajectories(view, out), draw_heatmap(view, out, args.at)):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
