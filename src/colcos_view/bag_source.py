"""A bag (``colcos-bag record``, ``deploy.sh --record``) as its figures see it.

The paths come from ``/robot_i/tracked_pose``, the screen from the recorded
``/arena/pheromone_image``, one robot's trace from its colour sensors and wheel commands;
the world (arena, pheromones, goals, release times) from the run's ``result.json``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from colcos_arena.trajectory import Trajectory
from colcos_bag.errors import BagError
from colcos_bag.reader import bag_info, read_messages
from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.spec import DEFAULT_SPEC, SENSOR_COUNT
from colcos_robot import controller
from colcos_view.run_source import (
    RunView,
    Screens,
    load_run,
    read_record,
    run_title,
    view_of,
)

# What load_bag and run_source.load_run raise for a bag or run directory they cannot read.
READ_ERRORS: tuple[type[Exception], ...] = (OSError, ValueError, BagError)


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
    bag = Path(bag)
    info = bag_info(bag)
    run_dir = bag.absolute().parent if run_dir is None else Path(run_dir)
    record = read_record(run_dir, f"give the run directory of bag {bag} with --run")
    present = {split[0] for t in info.topics
               if (split := names.split_robot_topic(t.name)) and split[1] == names.TRACKED_POSE}
    robots = [names.robot_name(i + 1) for i in range(len(record.robots))]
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
                commands.setdefault(stamp, codec.decode_wheel_cmd(msg)[1:])
        except MessageFormatError:
            malformed += 1
    if not images or not all(poses):
        raise BagError(f"bag {str(bag)!r}: no well-formed pheromone image or poses of every "
                       "robot")
    origin = min(min(p) for p in poses)
    common = sorted(set.intersection(*(set(p) for p in poses)))
    dropped = len(set.union(*(set(p) for p in poses))) - len(common)
    times = np.array([_stamp_s(s, origin) for s in common])
    dt_ns = round(record.control_period_s * 1e9)
    release_ns = [None if r.release_step is None else r.release_step * dt_ns
                  for r in record.robots]
    released = np.array([[rel is not None and s - origin >= rel for rel in release_ns]
                         for s in common], dtype=bool).reshape(len(common), len(robots))
    path = Trajectory(times, np.array([[p[s] for p in poses] for s in common],
                                      dtype=np.float64).reshape(len(common), len(robots), 3),
                      released)
    screens = Screens(np.array([_stamp_s(s, origin) for s in sorted(images)]),
                      tuple(images[s] for s in sorted(images)))
    shape = (record.arena.pixels_y, record.arena.pixels_x, 3)
    if screens.images[0].shape != shape:
        raise BagError(f"bag {str(bag)!r}: pheromone image {screens.images[0].shape}, but the "
                       f"arena of {run_dir / 'result.json'} has {shape}")
    view = view_of(record, path, f"{run_title(record)} (from the bag)", screens)
    rel = record.seconds(record.robots[robot - 1].release_step)
    trace = SensorTrace(
        name, np.array([_stamp_s(s, origin) for s in sorted(readings)]),
        controller.perceive(np.array([readings[s] for s in sorted(readings)], dtype=np.uint16
                                     ).reshape(-1, SENSOR_COUNT, 4), DEFAULT_SPEC),
        np.array([_stamp_s(s, origin) for s in sorted(commands)]),
        np.array([commands[s] for s in sorted(commands)], dtype=np.float64).reshape(-1, 2),
        rel, malformed)
    return BagRun(view, trace, dropped)


def add_source_arguments(parser: argparse.ArgumentParser, bag_help: str,
                         robot_help: str) -> None:
    """A run directory, or ``--bag`` with ``--run`` and ``--robot``: what a tool shows."""
    parser.add_argument("run_dir", type=Path, nargs="?",
                        help="run directory (result.json, trajectory.csv)")
    parser.add_argument("--bag", type=Path, help=bag_help)
    parser.add_argument("--run", type=Path, help="with --bag: the run directory with its "
                        "result.json (default: the bag's parent directory)")
    parser.add_argument("--robot", type=int, default=1, metavar="I", help=robot_help)


def load_source(parser: argparse.ArgumentParser, args: argparse.Namespace
                ) -> tuple[RunView, BagRun | None]:
    """The view of the run (and the bag read, if ``--bag``) that ``args`` name; usage errors
    exit through ``parser``; what a bag had to leave out is said on stderr.

    Raises:
        READ_ERRORS: the run directory or bag cannot be read.
    """
    if (args.run_dir is None) == (args.bag is None):
        parser.error("give a run directory or --bag BAG_DIR (one of them)")
    if args.bag is None and (args.run is not None or args.robot != 1):
        parser.error("--run and --robot go with --bag")
    if args.bag is None:
        return load_run(args.run_dir), None
    run = load_bag(args.bag, args.robot, args.run)
    for count, what in ((run.dropped_stamps, "pose stamps without every robot's pose"),
                        (run.trace.malformed, "malformed readings or commands")):
        if count:
            print(f"{parser.prog}: {args.bag}: left out {count} {what}", file=sys.stderr)
    return run.view, run
