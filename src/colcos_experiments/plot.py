"""colcos-plot: figures of one run in the style of the paper's Fig. 4, Fig. 6b-d and Fig. 7.

    colcos-plot RUN_DIR [-o OUT_DIR] [--at SECONDS]
    colcos-plot --bag BAG_DIR [--run RUN_DIR] [--robot I] [-o OUT_DIR] [--at SECONDS]

From a run directory's ``result.json`` and ``trajectory.csv`` (written by the arena) it
draws ``trajectories.png`` (every robot's path with heading arrows, goals, and the
half-width circle of each released repellent, as Fig. 7) and ``heatmap.png`` (the screen's
pheromone image at one moment with the robots and their four colour sensors, as Fig. 4).

From a bag (``colcos-bag record``, ``deploy.sh --record``) it draws the same two figures
with the paths from ``/robot_i/tracked_pose`` and the screen from the recorded
``/arena/pheromone_image``, and ``sensors_robot_I.png``: robot I's four colour-sensor
readings and its wheel commands over time (Fig. 6b-d). The world (arena, pheromones,
goals, release times) comes from the run's ``result.json`` (by default the bag's parent
directory, where deploy.sh puts it).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

from colcos_arena import pheromones
from colcos_arena import trajectory as trajectory_file
from colcos_interfaces_py.world import (
    ArenaConfig,
    PheromoneConfig,
    SpeciesConfig,
    TrialConfig,
    WorldConfig,
)
from colcos_arena.screen import render_layers
from colcos_arena.sensors import sensor_points
from colcos_arena.trajectory import Trajectory
from colcos_bag.errors import BagError
from colcos_experiments.figures import save
from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.settings import from_mapping
from colcos_interfaces_py.spec import BLUE, DEFAULT_SPEC, RED, SENSOR_COUNT

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Rectangle

HALF_WIDTH = math.sqrt(2.0 * math.log(2.0))  # half width at half maximum, in sigmas
ARROW_EVERY_S = 10.0
BAG_FIGURES = "bag-plots"  # default output folder of --bag, inside the run directory
# Sensor j sits at Y+, X+, Y-, X- of the robot frame (spec.SENSOR_ANGLES_RAD); X+ is forward.
SENSOR_LABELS = ("sensor 0 (left)", "sensor 1 (front)", "sensor 2 (right)", "sensor 3 (back)")
_POSE_TOPIC = re.compile(rf"^/(robot_[1-9][0-9]*)/{names.TRACKED_POSE}$")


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
    species: tuple[SpeciesConfig, ...] = ()  # further species (result.json, issue 7)
    control_period_s: float = 0.2
    image_period_s: float = 1.0
    release_s: tuple[float | None, ...] = ()  # each robot's release time (result.json)

    @property
    def world(self) -> WorldConfig:
        """The world's pheromones and timing (what rendering its screen needs)."""
        return WorldConfig(arena=self.arena, attractive=self.attractive,
                           repellent=self.repellent, species=self.species,
                           trial=TrialConfig(control_rate_hz=1.0 / self.control_period_s,
                                             image_period_s=self.image_period_s))


@dataclass(frozen=True)
class SensorTrace:
    """One robot's readings and commands from a bag, times in s from the bag's origin."""

    robot: str
    times: np.ndarray  # [T] reading stamps
    levels: np.ndarray  # [T, 4, 3] screen levels (R, G, B) under each sensor
    command_times: np.ndarray  # [C] command stamps
    commands: np.ndarray  # [C, 2] left, right wheel speed (rad/s)
    release_time_s: float | None
    malformed: int  # readings or commands the codec rejected (left out)


@dataclass(frozen=True)
class BagRun:
    """A bag read for plotting: the view, the trace of one robot, what had to be left out."""

    view: RunView
    trace: SensorTrace
    dropped_stamps: int  # pose stamps at which some robot's pose is missing (left out)


# --- sources -------------------------------------------------------------------------------
def _read_record(run_dir: Path, hint: str = "") -> dict[str, Any]:
    result_path = run_dir / "result.json"
    if not result_path.is_file():
        raise FileNotFoundError(f"{run_dir}: no result.json ({hint or 'not a run directory?'})")
    record: dict[str, Any] = json.loads(result_path.read_text(encoding="utf-8"))
    for key in ("arena", "pheromones", "goals"):
        if key not in record:
            raise ValueError(f"{result_path}: no {key!r} (written by an older colcos?)")
    return record


def _title(record: dict[str, Any]) -> str:
    outcome = "success" if record["success"] else "failure"
    t_f = record.get("finishing_time_s")
    return (f"seed {record['seed']}, {len(record['robots'])} robots: {outcome}"
            + (f", T_f = {t_f:.1f} s" if t_f is not None else ""))


def _view(record: dict[str, Any], path: Trajectory, title: str,
          screens: Screens | None = None) -> RunView:
    return RunView(from_mapping(ArenaConfig, record["arena"], "arena"),
                   from_mapping(PheromoneConfig, record["pheromones"]["attractive"],
                                "pheromones.attractive"),
                   from_mapping(PheromoneConfig, record["pheromones"]["repellent"],
                                "pheromones.repellent"),
                   np.array([g["position"] for g in record["goals"]], dtype=np.float64),
                   path, title, screens,
                   tuple(from_mapping(SpeciesConfig, one, f"pheromones.species[{i}]")
                         for i, one in enumerate(record["pheromones"].get("species", []))),
                   float(record.get("control_period_s", 0.2)),
                   float(record.get("image_period_s", 1.0)),
                   tuple(r.get("release_time_s") for r in record.get("robots", [])))


def load_run(run_dir: Path) -> RunView:
    """Read a run directory (result.json + trajectory.csv)."""
    run_dir = Path(run_dir)
    hint = (f"a bag directory: use colcos-plot --bag {run_dir}"
            if (run_dir / "metadata.yaml").is_file() else "")
    record = _read_record(run_dir, hint)
    return _view(record, trajectory_file.read(run_dir), _title(record))


def _stamp_s(stamp_ns: int, origin_ns: int) -> float:
    return round((stamp_ns - origin_ns) / 1e9, 9)  # as trajectory.csv writes its times


def load_bag(bag: Path, robot: int = 1, run_dir: Path | None = None) -> BagRun:
    """Read a bag for the figures: every robot's poses, the screen images, robot ``robot``'s
    readings and commands; the world from ``run_dir``'s result.json (default: the bag's
    parent directory).

    Time 0 is the earliest tracked-pose stamp (the trial's start in a lockstep run). A pose
    stamp at which some robot has no pose in the bag is left out (and counted).

    Raises:
        BagError: not a bag, or the bag lacks the topics the figures need.
        FileNotFoundError, ValueError: no usable result.json.
    """
    from colcos_bag.reader import bag_info, read_messages

    bag = Path(bag)
    info = bag_info(bag)
    run_dir = bag.absolute().parent if run_dir is None else Path(run_dir)
    record = _read_record(run_dir, f"give the run directory of bag {bag} with --run")
    present = {m.group(1) for t in info.topics if (m := _POSE_TOPIC.match(t.name))}
    robots = [names.robot_name(i + 1) for i in range(len(record["robots"]))]
    if sorted(present) != sorted(robots):
        raise BagError(f"bag {str(bag)!r} has tracked poses of {sorted(present)}, expected "
                       f"{robots} (the {len(robots)} robots of {run_dir / 'result.json'})")
    if not 1 <= robot <= len(robots):
        raise BagError(f"robot {robot!r} must be in 1..{len(robots)} (the robots of the bag)")
    name = names.robot_name(robot)
    colour = names.robot_topic(name, names.COLOUR_SENSORS)
    command = names.robot_topic(name, names.WHEEL_CMD)
    counts = {t.name: t.message_count for t in info.topics}
    missing = [t for t in (names.PHEROMONE_IMAGE, colour, command) if not counts.get(t)]
    if missing:
        raise BagError(f"bag {str(bag)!r} holds no message on {', '.join(missing)}")
    pose_topics = {names.robot_topic(r, names.TRACKED_POSE): i for i, r in enumerate(robots)}
    poses: list[dict[int, tuple[float, float, float]]] = [{} for _ in robots]
    images: dict[int, np.ndarray] = {}
    readings: dict[int, np.ndarray] = {}
    commands: dict[int, tuple[float, float]] = {}
    malformed = 0
    for topic, _, _, msg in read_messages(bag, [*pose_topics, names.PHEROMONE_IMAGE, colour,
                                                command]):
        stamp = codec.stamp_ns(msg.header.stamp)
        try:
            if topic in pose_topics:
                poses[pose_topics[topic]].setdefault(stamp, codec.decode_pose(msg))
            elif topic == names.PHEROMONE_IMAGE:
                images[stamp] = codec.decode_rgb_image(msg)
            elif topic == colour:  # a re-sent first reading is in the bag twice
                readings.setdefault(stamp, codec.decode_colour_sensors(msg))
            else:
                commands.setdefault(stamp, codec.decode_wheel_cmd(
                    msg, DEFAULT_SPEC.max_wheel_speed_rad_s)[1:])
        except MessageFormatError:
            malformed += 1
    if not images or not all(poses):
        raise BagError(f"bag {str(bag)!r}: no well-formed pheromone image or poses of every "
                       "robot")
    origin = min(min(p) for p in poses)
    common = sorted(set.intersection(*(set(p) for p in poses)))
    dropped = len(set.union(*(set(p) for p in poses))) - len(common)
    times = np.array([_stamp_s(s, origin) for s in common])
    release_ns = [None if r.get("release_time_s") is None
                  else round(r["release_time_s"] * 1e9) for r in record["robots"]]
    released = np.array([[rel is not None and s - origin >= rel for rel in release_ns]
                         for s in common], dtype=bool).reshape(len(common), len(robots))
    path = Trajectory(times, np.array([[p[s] for p in poses] for s in common],
                                      dtype=np.float64).reshape(len(common), len(robots), 3),
                      released)
    screens = Screens(np.array([_stamp_s(s, origin) for s in sorted(images)]),
                      tuple(images[s] for s in sorted(images)))
    shape = (record["arena"]["pixels_y"], record["arena"]["pixels_x"], 3)
    if screens.images[0].shape != shape:
        raise BagError(f"bag {str(bag)!r}: pheromone image {screens.images[0].shape}, but the "
                       f"arena of {run_dir / 'result.json'} has {shape}")
    view = _view(record, path, f"{_title(record)} (from the bag)", screens)
    rel = record["robots"][robot - 1]["release_time_s"]
    trace = SensorTrace(
        name, np.array([_stamp_s(s, origin) for s in sorted(readings)]),
        codec.counts_to_levels(np.array([readings[s] for s in sorted(readings)], dtype=np.uint16
                                        ).reshape(-1, SENSOR_COUNT, 4), DEFAULT_SPEC),
        np.array([_stamp_s(s, origin) for s in sorted(commands)]),
        np.array([commands[s] for s in sorted(commands)], dtype=np.float64).reshape(-1, 2),
        rel, malformed)
    return BagRun(view, trace, dropped)


# --- figures -------------------------------------------------------------------------------
def releases_at(view: RunView, index: int) -> tuple[np.ndarray, np.ndarray]:
    """(release positions ``[N, 2]``, active ``[N]``) at trajectory row ``index``.

    A released robot stands still, so its repellent lies where it stood when released.
    """
    released = view.path.released[index]
    first = np.argmax(view.path.released, axis=0)  # first row released, per robot
    xy = view.path.poses[first, np.arange(released.size), :2]
    return xy, released


def screen_at(view: RunView, index: int) -> np.ndarray:
    """The screen image at trajectory row ``index``: recorded (a bag) or rendered."""
    if view.screens is not None:
        return view.screens.at(float(view.path.times[index]))
    xy, active = releases_at(view, index)
    world = view.world
    dt = world.dt
    if len(view.release_s) == active.size:  # when each release was made (the arena's record)
        made = np.array([np.nan if s is None else s for s in view.release_s])
    else:  # no record: the first row that shows it (the node records a release a row late)
        made = view.path.times[np.argmax(view.path.released, axis=0)]
    steps = np.where(active, np.rint(np.nan_to_num(made) / dt), -1).astype(np.int64)
    layers = pheromones.layers(world, view.goals[None], xy[None], active[None],
                               (steps * dt)[None])
    step = round(float(view.path.times[index]) / dt)
    shown = pheromones.image_steps(world, step, steps[None])[0] * dt  # what the screen showed
    return render_layers(layers, float(shown), view.arena)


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
        ax.add_patch(Circle(poses[-1, i, :2], DEFAULT_SPEC.radius_m, color=c, alpha=0.8))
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
        ax.annotate(name.replace("robot_", ""), (x, y), color="white", fontsize=7,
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


# --- command line --------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="colcos-plot", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, nargs="?",
                        help="run directory (result.json, trajectory.csv)")
    parser.add_argument("--bag", type=Path, help="draw from this bag instead (paths, screen "
                        "images, one robot's sensors and commands)")
    parser.add_argument("--run", type=Path, help="with --bag: the run directory with its "
                        "result.json (default: the bag's parent directory)")
    parser.add_argument("--robot", type=int, default=1, metavar="I",
                        help="with --bag: whose sensor traces to draw (default 1)")
    parser.add_argument("-o", "--out", type=Path, help="where to write the PNGs (default: the "
                        f"run directory; with --bag: RUN_DIR/{BAG_FIGURES})")
    parser.add_argument("--at", type=float, help="heat map time in s (default: the end)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if (args.run_dir is None) == (args.bag is None):
        parser.error("give a run directory or --bag BAG_DIR (one of them)")
    if args.bag is None and (args.run is not None or args.robot != 1):
        parser.error("--run and --robot go with --bag")
    try:
        if args.bag is None:
            view = load_run(args.run_dir)
            out = args.out or args.run_dir
        else:
            run = load_bag(args.bag, args.robot, args.run)
            view = run.view
            out = args.out or (args.run or args.bag.absolute().parent) / BAG_FIGURES
            for count, what in ((run.dropped_stamps, "pose stamps without every robot's pose"),
                                (run.trace.malformed, "malformed readings or commands")):
                if count:
                    print(f"colcos-plot: {args.bag}: left out {count} {what}", file=sys.stderr)
    except (OSError, ValueError, BagError) as err:
        print(f"colcos-plot: {err}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    written = [draw_trajectories(view, out), draw_heatmap(view, out, args.at)]
    if args.bag is not None:
        written.append(draw_sensor_traces(run.trace, view.title, out))
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
