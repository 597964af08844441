"""What ``/arena/status`` says and the progress line of the log, from the simulation and the
arena's counters (the node wraps them in a DiagnosticArray)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from colcos_arena.node.effects import Effect, Level, Log, SendStatus
from colcos_arena.node.single import TrialState
from colcos_interfaces_py import names, status_format
from colcos_interfaces_py.world import WorldConfig


class Periodic:
    """A schedule in sim time: due at the first call, then ``period_s`` after the last time
    it was due (or whenever forced)."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.next_s = 0.0

    def due(self, time_s: float, force: bool = False) -> bool:
        """Whether it is due at sim time ``time_s``; if so, the next time is set."""
        if not force and time_s + 1e-9 < self.next_s:
            return False
        self.next_s = time_s + self.period_s
        return True


class Reporter:
    """``/arena/status`` and the progress line on their schedules, and the counters they and
    result.json report: late commands and rejected messages by kind (the first of each kind
    is logged)."""

    def __init__(self, status_period_s: float, progress_period_s: float) -> None:
        self.status_due = Periodic(status_period_s)
        self.progress_due = Periodic(progress_period_s)
        self.late_commands = 0
        self.rejected: dict[str, int] = {}

    def reject(self, kind: str, what: str) -> list[Effect]:
        """Count a rejected message of ``kind``; the first of each kind is logged."""
        first = kind not in self.rejected
        self.rejected[kind] = self.rejected.get(kind, 0) + 1
        return [Log(Level.WARNING, f"rejected {what}")] if first else []

    def due(self, time_s: float, force: bool = False) -> bool:
        """Whether the status is due at sim time ``time_s`` (or ``force``d); asked before the
        trial's state is gathered for :meth:`status`, which is not every step."""
        return self.status_due.due(time_s, force)

    def status(self, trial: TrialState, *, running: bool, real_time_factor: float,
               lost: Sequence[str] | None, stamp: int, force: bool = False) -> list[Effect]:
        """The status, once :meth:`due`, and the progress line if that is due too (or
        ``force``d); ``lost``: as :func:`values`."""
        out: list[Effect] = [SendStatus(values(
            trial, running=running, real_time_factor=real_time_factor,
            late_commands=self.late_commands, rejected=sum(self.rejected.values()), lost=lost),
            warns(trial, lost or ()), stamp)]
        if self.progress_due.due(trial.time_s, force):
            out.append(Log(Level.INFO, progress_line(trial, real_time_factor)))
        return out


def opening_lines(config: WorldConfig, *, rig: bool, recorder_waits: bool,
                  recorder_joins: bool) -> list[str]:
    """What the arena says when it is up: the trial it runs (and, where the recorder takes
    part but is not waited for, that it is not)."""
    trial = config.trial
    lines = ["real time waits for no one, the recorder neither: it counts what it missed "
             "(colcos-bag info)"] if recorder_joins and not recorder_waits else []
    source = "rig mode: tracked poses" if rig else f"{trial.sensing.value} sensing"
    return [*lines, f"arena: {config.robots.count} robots, seed {trial.seed}, "
            f"{trial.timing.value}, {source}, dt {config.dt} s, T_out {trial.t_out_s} s; "
            "waiting for robots"]


def real_time_factor(sim_time_s: float, wall_s: float) -> float:
    """Sim time per wall time since the start (0 before it)."""
    return sim_time_s / wall_s if wall_s > 0 else 0.0


def state(trial: TrialState, running: bool) -> str:
    """``waiting`` before the start, ``running``, then ``finished``."""
    if not running:
        return names.STATE_WAITING
    return names.STATE_FINISHED if trial.finished else names.STATE_RUNNING


def values(trial: TrialState, *, running: bool, real_time_factor: float, late_commands: int,
           rejected: int, lost: Sequence[str] | None = None) -> dict[str, str]:
    """The status key-values of the trial; ``lost``: rig mode's robots without a tracked pose
    (None outside rig mode: no ``lost`` key).

    Besides the counts, which robots are done (released, or stopped in the ablation), the
    goal each of them holds (``robot_2:0``: robot_2 on goal 0, as result.json numbers goals)
    and which are unresponsive, so that a live view can draw each robot's state."""
    assigned = trial.assigned
    done = np.flatnonzero(trial.done)
    out = {
        names.STATUS_STATE: state(trial, running),
        names.STATUS_SIM_TIME: f"{trial.time_s:.3f}",
        "step": str(trial.step), "robots_done": f"{done.size}/{trial.robots}",
        "goals_occupied": f"{int((assigned >= 0).sum())}/{trial.goals}",
        "unresponsive": str(int((~trial.responsive).sum())),
        "real_time_factor": f"{real_time_factor:.2f}", "late_commands": str(late_commands),
        "rejected_messages": str(rejected),
        names.STATUS_DONE_ROBOTS: _names(done),
        names.STATUS_ASSIGNED_GOALS: status_format.format_goal_assignments(
            (names.robot_name(int(i) + 1), int(assigned[i])) for i in done
            if assigned[i] >= 0),
        names.STATUS_UNRESPONSIVE_ROBOTS: _names(np.flatnonzero(~trial.responsive)),
    }
    if lost is not None:
        out[names.STATUS_LOST] = status_format.format_robots(lost)
    if trial.finished:
        out["success"] = str(trial.success).lower()
        out["reason"] = trial.reason
    return out


def _names(indices: np.ndarray) -> str:
    return status_format.format_robots(names.robot_name(int(i) + 1) for i in indices)


def warns(trial: TrialState, lost: Sequence[str] = ()) -> bool:
    """The status is a warning while a robot is unresponsive or its tracked pose is lost."""
    return bool((~trial.responsive).any() or lost)


def progress_line(trial: TrialState, real_time_factor: float) -> str:
    """The log's progress line."""
    word = "released" if trial.repellent else "stopped"
    return (f"t = {trial.time_s:7.1f} s  {word} {int(trial.done.sum())}/{trial.robots}  "
            f"goals {int((trial.assigned >= 0).sum())}/{trial.goals}  "
            f"real-time factor {real_time_factor:6.1f}x")
