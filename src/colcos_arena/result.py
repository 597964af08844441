"""result.json: the referee's record of one trial (schema in docs/interfaces.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from colcos_arena.trial import Simulation
from colcos_interfaces_py.names import robot_name
from colcos_interfaces_py.settings import to_plain

# Fields that depend on the wall clock or the machine, left out of reproducibility checks.
WALL_CLOCK_FIELDS = ("wall_time_s", "real_time_factor", "late_commands", "rejected_messages",
                     "resent_readings")


def _time(step: int, dt: float) -> float | None:
    return None if step < 0 else round(step * dt, 9)


# Where a run was when it ended: in the trial (refereed, or interrupted), in the arena's
# start-up barrier (interrupted, or timed out waiting for robots), or before any arena ran.
PHASES = ("trial", "start-up", "launch")
_INTERRUPTED_IN = {"trial": "interrupted before the trial ended",
                   "start-up": "interrupted during start-up, before the trial began",
                   "launch": "interrupted before the arena started"}


def trial_record(sim: Simulation, trial: int = 0, *, interrupted: bool = False,
                 phase: str = "trial", stopped: str | None = None,
                 extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The result.json record of trial ``trial`` of ``sim``.

    ``phase`` (one of :data:`PHASES`) is where the run was when it ended; ``stopped`` is why
    a trial that never began ended (a start-up timeout), which then fails with failure
    ``start-up``.
    """
    if phase not in PHASES:
        raise ValueError(f"phase {phase!r}: expected one of {', '.join(PHASES)}")
    cfg = sim.config
    dt = cfg.dt
    verdict = sim.verdict(trial)
    success = bool(sim.success[trial]) and not interrupted and stopped is None
    if interrupted:
        reason, failure = _INTERRUPTED_IN[phase], "interrupted"
    elif stopped is not None:
        reason, failure = stopped, "start-up"
    else:
        reason, failure = verdict.reason, "" if success else verdict.failure
    assigned = sim.assigned()[trial]
    robots = []
    for i in range(cfg.robots.count):
        if not sim.responsive[trial, i]:
            state = "unresponsive"
        elif sim.released[trial, i]:
            state = "released"
        elif sim.zero[trial, i] and sim.stop_step[trial, i] >= 0:
            state = "stopped"
        else:
            state = "moving"
        x, y, heading = (float(v) for v in sim.poses[trial, i])
        robots.append({
            "name": robot_name(i + 1),
            "state": state,
            "stop_time_s": _time(int(sim.stop_step[trial, i]), dt),
            "release_time_s": _time(int(sim.release_step[trial, i]), dt),
            "position": [x, y],
            "heading": heading,
            "goal": int(assigned[i]) if assigned[i] >= 0 else None,
            "released": bool(sim.released[trial, i]),
            "responsive": bool(sim.responsive[trial, i]),
            "lost_time_s": _time(int(sim.lost_step[trial, i]), dt),
            "rejoined_time_s": _time(int(sim.rejoin_step[trial, i]), dt),
        })
    goals = [{"position": [float(v) for v in sim.goals[trial, g]],
              "occupants": [robot_name(i + 1) for i in verdict.occupants[g]]}
             for g in range(sim.goals.shape[1])]
    record: dict[str, Any] = {
        "success": success,
        "reason": reason,
        "failure": failure,
        "phase": phase,
        "seed": sim.seeds[trial],
        "mode": cfg.trial.mode.value,
        "timing": cfg.trial.timing.value,
        "sensing": cfg.trial.sensing.value,
        "finishing_time_s": _time(int(sim.finish_step[trial]), dt) if success else None,
        "sim_time_s": round(sim.trial_time_s(trial), 9),
        "t_out_s": cfg.trial.t_out_s,
        "control_period_s": dt,
        "image_period_s": cfg.trial.image_period_s,
        "interrupted": interrupted,
        "arena": to_plain(cfg.arena),
        "pheromones": {"attractive": to_plain(cfg.attractive),
                       "repellent": to_plain(cfg.repellent),
                       "species": to_plain(cfg.species)},
        "robots": robots,
        "goals": goals,
    }
    record.update(extra or {})
    return record


def write(record: dict[str, Any], out_dir: Path) -> Path:
    """Write ``result.json`` atomically into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "result.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def reproducible_part(record: dict[str, Any]) -> dict[str, Any]:
    """The record without its wall-clock fields (what equal seeds must reproduce)."""
    return {k: v for k, v in record.items() if k not in WALL_CLOCK_FIELDS}


def summary_lines(record: dict[str, Any], out_dir: str | None = None) -> list[str]:
    """A human summary of a result record."""
    outcome = "SUCCESS" if record["success"] else "FAILURE"
    t_f = record["finishing_time_s"]
    lines = [f"{outcome}: {record['reason']}",
             f"seed {record['seed']}, {record['timing']}, {len(record['robots'])} robots, "
             f"sim time {record['sim_time_s']:.1f} s of T_out {record['t_out_s']:.0f} s"
             + (f", finishing time T_f = {t_f:.1f} s" if t_f is not None else "")]
    for robot in record["robots"]:
        goal = "no goal" if robot["goal"] is None else f"goal {robot['goal']}"
        stop = robot["stop_time_s"]
        when = f" at {stop:.1f} s" if stop is not None and not math.isnan(stop) else ""
        lines.append(f"  {robot['name']:>9}: {robot['state']:<12} {goal}{when}")
    if "wall_time_s" in record:
        lines.append(f"wall time {record['wall_time_s']:.1f} s, real-time factor "
                     f"{record['real_time_factor']:.1f}x")
    if out_dir:
        lines.append(f"run directory: {out_dir}")
    return lines
