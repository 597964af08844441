"""The twin's world, plain (no ROS): the rehearsal's events in (a physics tick with the
bytes the bridge wrote, the display's frame, the arena's status, a tracked pose, a camera
exposure or a frame due while the camera is busy), what to do out (bytes for the bridge,
the exposure to render, whether a stalled frame is published or named); every time is an
argument. ``node.TwinNode`` adapts it to topics, timers and the camera thread."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from colcos_arena import placement
from colcos_interfaces_py import names
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import WorldConfig
from colcos_rig import frames
from colcos_rig.rig_config import RigConfig
from colcos_twin.bodies import Bodies
from colcos_twin.camera import CAMERA_STALL_S, TwinCamera
from colcos_twin.config import TwinConfig
from colcos_twin.light import Light, Sensed
from colcos_twin.measure import TRUTH_COLUMNS, TRUTH_FILE, TRUTH_PERIOD_S, Measurements
from colcos_twin.radio import RadioTwin

# Independent random streams of the twin's seed (the camera's is camera.CAMERA_STREAM = 1).
LIGHT_STREAM, RADIO_STREAM = 2, 3
MAX_STEP_S = 0.1  # a stall longer than this is not motion


def stream(seed: int, key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed,
                                                                      spawn_key=(key,))))


@dataclass(frozen=True)
class TwinSetup:
    """What the twin emulates: the rig (screen, robots' markers), the world (start poses),
    the twin YAML, the radio IDs, where the dongle's pseudo-terminal is linked."""

    rig: RigConfig
    world: WorldConfig
    config: TwinConfig
    radio_ids: dict[str, int]
    pty_link: Path
    report: Path | None = None

    @property
    def robots(self) -> tuple[str, ...]:
        return tuple(sorted((r for r, _ in self.rig.robots), key=names.robot_index))


@dataclass(frozen=True)
class Exposure:
    """A camera frame exposed: its stamp, when (twin s), the bodies' poses, which robots are
    on the screen (indices), the time since the trial started (-1 before)."""

    stamp: int
    at_s: float
    poses: np.ndarray
    on: list[int]
    fault_s: float


class Stall(Enum):
    """What a frame due while the camera is busy means for the exposure it waits for."""

    NONE = "none"  # not late (or nothing exposed)
    LATE = "late"  # rendered but not published CAMERA_STALL_S after: publish it now
    STUCK = "stuck"  # not rendered CAMERA_STALL_S after, first seen: name where the render is


class TwinLoop:
    """The bodies, light, radio and camera model of a twin, and what it measures.

    ``clock()`` is read when a robot's telemetry is made (its request time and the
    firmware's system time), as the radio's replies are made during a tick."""

    def __init__(self, setup: TwinSetup, clock: Callable[[], float]) -> None:
        self.setup = setup
        self.clock = clock
        config = setup.config
        self.robots = setup.robots
        arena = setup.rig.arena
        self.bodies = Bodies(placement.initial_poses(setup.world, DEFAULT_SPEC), DEFAULT_SPEC,
                             arena)
        self.light = Light(DEFAULT_SPEC, arena, config.sensors, stream(config.seed,
                                                                        LIGHT_STREAM))
        self.radio = RadioTwin(setup.radio_ids, config.radio, config.silent,
                               stream(config.seed, RADIO_STREAM), faults_from_s=math.inf)
        self.camera = TwinCamera.from_config(config, setup.rig)
        self.surface = np.zeros((arena.pixels_y, arena.pixels_x, 3), np.uint8)  # screen off
        self.surfaces = 0
        self.measure = Measurements(self.robots)
        self.last_tick = 0.0
        self.trial_start: float | None = None
        self.start_heard_s: float | None = None  # the trial's sim time in the first status
        self.sensed: Sensed | None = None  # this tick's sensing (made when a reply is due)
        self.asked: dict[str, float] = {}  # robot: when its latest telemetry was made
        self.commands = {r: 0 for r in self.robots}
        self.truth_path: list[tuple[float, np.ndarray]] = []  # (trial time, poses), 5 Hz
        self.frames_skipped = 0  # camera frames due while the last was still rendering
        self.camera_stalls = 0  # exposures not published CAMERA_STALL_S after
        self.stall_logged = -1  # the stamp of the last exposure seen stalled

    def fault_time(self, now: float) -> float:
        """Time since the trial started (-1 before: no fault yet)."""
        return -1.0 if self.trial_start is None else now - self.trial_start

    def show(self, surface: np.ndarray) -> str | None:
        """The display shows ``surface``; why it is ignored (not the screen's shape), or None."""
        if surface.shape != self.surface.shape:
            return (f"ignoring a display surface of {surface.shape}: the rig's screen is "
                    f"{self.surface.shape}")
        self.surface = surface
        self.surfaces += 1
        return None

    def status(self, state: str, elapsed: float, now: float) -> bool:
        """The arena's status says ``state`` ``elapsed`` s into the trial; True when this
        dates the trial's start (the first running status), from which faults count."""
        if self.trial_start is not None or state != names.STATE_RUNNING:
            return False
        self.trial_start = now - elapsed  # a late status still dates the start
        self.start_heard_s = elapsed
        self.radio.start_faults(self.trial_start)
        return True

    def tracked(self, robot: str, stamp: int, pose: tuple[float, float, float],
                now: float) -> None:
        """The tracker published ``robot``'s pose of the frame ``stamp`` at ``now``."""
        self.measure.tracked(robot, stamp, pose, now)

    def tick(self, now: float, data: bytes) -> bytes:
        """One physics step at ``now``: the bridge's bytes in, wheels, motion; the bytes the
        radio sends back."""
        dt = now - self.last_tick
        self.last_tick = now
        if data:
            self.radio.receive(data, now)
        self.radio.advance(now)
        for i, robot in enumerate(self.robots):
            self.bodies.set_wheels(i, *self.radio.wheels(robot))
            taken = self.radio.commands(robot)
            if taken > self.commands[robot]:
                self.commands[robot] = taken
                asked = self.asked.pop(robot, None)
                if asked is not None:
                    self.measure.telemetry_to_command_s.append(now - asked)
        if dt > 0:
            self.bodies.step(min(dt, MAX_STEP_S))
        self.sensed = None
        return self.radio.due(now, self._telemetry)

    def _telemetry(self, robot: str) -> frames.Telemetry:
        if self.sensed is None:
            self.sensed = self.light.sense(self.surface, self.bodies.poses)
        self.asked[robot] = self.clock()
        i = self.robots.index(robot)
        return self.sensed.telemetry(i, self.setup.radio_ids[robot],
                                     system_time=int(self.clock() * 1000))

    def expose(self, stamp: int, now: float) -> Exposure:
        """A frame stamped ``stamp`` is exposed at ``now`` (the camera is free)."""
        # A robot is on the screen once it is switched on, i.e. from its first telemetry
        # request: the calibration before (which needs the corner markers unhidden) sees none.
        on = [i for i, r in enumerate(self.robots) if self.radio.requested(r)]
        return Exposure(stamp, now, self.bodies.poses, on, self.fault_time(now))

    def busy(self, waiting: Exposure | None, rendered: bool, now: float) -> Stall:
        """A frame came due at ``now`` while ``waiting`` (``rendered`` or not) is not yet
        published: it is skipped. Once an exposure waited CAMERA_STALL_S, it is one stall
        (a stalled camera loses every robot): rendered, its wake-up is late or lost (LATE:
        publish it); still rendering, STUCK the first time, NONE after."""
        self.frames_skipped += 1
        if waiting is None or now - waiting.at_s < CAMERA_STALL_S:
            return Stall.NONE
        first = self.stall_logged != waiting.stamp
        self.stall_logged = waiting.stamp
        if first:
            self.camera_stalls += 1
        if rendered:
            return Stall.LATE
        return Stall.STUCK if first else Stall.NONE

    def published(self, exposure: Exposure, now: float) -> None:
        """The frame of ``exposure`` went out at ``now``: measured, and its poses kept for the
        true paths (every TRUTH_PERIOD_S of trial time)."""
        self.measure.rendered(exposure.stamp, exposure.poses, now, exposure.at_s)
        t = self.fault_time(exposure.at_s)
        if self.trial_start is not None and t >= 0.0 and (
                not self.truth_path or t >= self.truth_path[-1][0] + TRUTH_PERIOD_S - 1e-9):
            self.truth_path.append((t, exposure.poses))

    def report(self, ran_s: float, pty_write_failures: int) -> dict[str, Any]:
        """The twin's measurements (``--report``)."""
        return {**self.measure.report(), "radio": self.radio.status(),
                "pty_write_failures": pty_write_failures, "display_surfaces": self.surfaces,
                "camera_frames_skipped": self.frames_skipped,
                "camera_stalls": self.camera_stalls,
                "camera_rate_hz": self.setup.config.camera.rate_hz,
                "trial_started_s": self.trial_start, "start_heard_s": self.start_heard_s,
                "ran_s": ran_s}

    def write_report(self, path: Path, ran_s: float, pty_write_failures: int) -> None:
        """The report at ``path`` (JSON) and the true paths beside it (TRUTH_FILE)."""
        path.write_text(json.dumps(self.report(ran_s, pty_write_failures), indent=2) + "\n",
                        encoding="utf-8")
        with open(path.with_name(TRUTH_FILE), "w", newline="", encoding="utf-8") as f:
            out = csv.writer(f)
            out.writerow(TRUTH_COLUMNS)
            for t, poses in self.truth_path:
                for robot, (x, y, heading) in zip(self.robots, poses):
                    out.writerow([f"{t:.3f}", robot, repr(float(x)), repr(float(y)),
                                  repr(float(heading))])
