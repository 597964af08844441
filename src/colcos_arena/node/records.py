"""The end of a trial: result.json with the arena's counters, trajectory.csv, and the lines
that sum it up in the log."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from colcos_arena import result, trajectory
from colcos_arena.node import rig
from colcos_arena.tracked import TrackedSimulation
from colcos_arena.trial import Simulation


def write(sim: Simulation, poses: trajectory.Trajectory, out_dir: Path, *,
          robots: Sequence[str], interrupted: bool, wall_s: float, real_time_factor: float,
          late_commands: int, resent_readings: int, rejected: Mapping[str, int],
          phase: str = "trial", stopped: str | None = None,
          present: Sequence[str] | None = None) -> list[str]:
    """Write trial 0's result.json and its ``poses`` as trajectory.csv into ``out_dir``;
    returns the summary lines to log, the last one naming result.json.

    ``phase``, ``stopped``: as ``result.trial_record``; ``present``: in start-up, the robots
    that were there.
    """
    record = result.trial_record(
        sim, 0, interrupted=interrupted, phase=phase, stopped=stopped,
        robots_present=tuple(present) if present is not None else None,
        counters=result.ArenaCounters(round(wall_s, 3), round(real_time_factor, 3),
                                      late_commands, resent_readings,
                                      dict(sorted(rejected.items()))),
        tracking=(rig.tracking_record(sim, robots) if isinstance(sim, TrackedSimulation)
                  else None))
    path = result.write(record, out_dir)
    trajectory.write(poses, out_dir)
    return [*result.summary_lines(record), f"wrote {path}"]
