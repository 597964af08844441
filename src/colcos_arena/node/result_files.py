"""The end of a trial: result.json with the arena's counters, trajectory.csv, and the lines
that sum it up in the log."""

from __future__ import annotations

from pathlib import Path

from colcos_arena import result, trajectory
from colcos_arena.node.effects import WriteResult
from colcos_arena.node.single import SingleTrial


def write(trial: SingleTrial, out_dir: Path, values: WriteResult) -> list[str]:
    """Write the trial's result.json (with the loop's ``values``) and its pose log as
    trajectory.csv into ``out_dir``; returns the summary lines to log, the last one naming
    result.json.

    ``values.phase``, ``values.stopped``: as ``result.trial_record``; ``values.present``: in
    start-up, the robots that were there.
    """
    present = values.present
    record = result.trial_record(
        trial.sim, 0, interrupted=values.interrupted, phase=values.phase,
        stopped=values.stopped, robots_present=tuple(present) if present is not None else None,
        counters=result.ArenaCounters(round(values.wall_s, 3),
                                      round(values.real_time_factor, 3),
                                      values.late_commands, values.resent_readings,
                                      dict(sorted(values.rejected.items()))),
        tracking=trial.tracking())
    path = result.write(record, out_dir)
    trajectory.write(trial.pose_log.trajectory(), out_dir)
    return [*result.summary_lines(record), f"wrote {path}"]
