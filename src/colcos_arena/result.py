"""result.json: the referee's record of one trial (schema in docs/interfaces.md).

:class:`TrialRecord` keeps the trial's events as control steps; the seconds result.json holds
are derived from them once (:meth:`TrialRecord.seconds`). :func:`load` reads a file back.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, cast, get_args

from colcos_arena.errors import ResultError
from colcos_arena.trial import Simulation
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.names import robot_name
from colcos_interfaces_py.settings import from_mapping, to_plain
from colcos_interfaces_py.world import (
    ArenaConfig,
    ArenaMode,
    PheromoneConfig,
    Sensing,
    SpeciesConfig,
    Timing,
)

# Fields that depend on the wall clock or the machine, left out of reproducibility checks.
WALL_CLOCK_FIELDS = ("wall_time_s", "real_time_factor", "late_commands", "rejected_messages",
                     "resent_readings")

# Where a run was when it ended: in the trial (refereed, or interrupted), in the arena's
# start-up barrier (interrupted, or timed out waiting for robots), or before any arena ran.
Phase = Literal["trial", "start-up", "launch"]
PHASES: tuple[Phase, ...] = get_args(Phase)
_INTERRUPTED_IN = {"trial": "interrupted before the trial ended",
                   "start-up": "interrupted during start-up, before the trial began",
                   "launch": "interrupted before the arena started"}
RobotState = Literal["released", "stopped", "moving", "unresponsive"]
ROBOT_STATES: tuple[RobotState, ...] = get_args(RobotState)


def seconds(step: int | None, dt: float) -> float | None:
    """Sim time (s, to the nanosecond) of control step ``step``; None for never."""
    return None if step is None else round(step * dt, 9)


def _step(time_s: object, dt: float) -> int | None:
    """The control step of a time result.json holds (null: never)."""
    if time_s is None:
        return None
    if not isinstance(time_s, (int, float)) or isinstance(time_s, bool) \
            or not math.isfinite(time_s):
        raise TypeError(f"time {time_s!r}: expected a number of seconds or null")
    return round(time_s / dt)


def _never(step: int) -> int | None:
    return None if step < 0 else step


@dataclass(frozen=True)
class RobotResult:
    """One robot at the end of a trial; events as control steps (None: never)."""

    name: str
    state: RobotState
    stop_step: int | None  # the start of its final run of zero commands
    release_step: int | None
    position: tuple[float, float]
    heading: float
    goal: int | None  # the goal it stands on once finished
    released: bool
    responsive: bool
    lost_step: int | None  # marked unresponsive
    rejoin_step: int | None  # answered again after it was lost


@dataclass(frozen=True)
class GoalResult:
    """One goal at the end of a trial and the robots on it."""

    position: tuple[float, float]
    occupants: tuple[str, ...]


@dataclass(frozen=True)
class ArenaCounters:
    """What the arena node counted; depends on the wall clock and the machine."""

    wall_time_s: float
    real_time_factor: float
    late_commands: int
    resent_readings: int
    rejected_messages: Mapping[str, int]


@dataclass(frozen=True)
class TrackedRobot:
    """Rig mode: one robot's tracked pose at the end (the current loss's first step)."""

    name: str
    lost: bool
    lost_since_step: int | None
    times_lost: int


@dataclass(frozen=True)
class Tracking:
    """Rig mode: which robots' tracked poses were lost, and when."""

    pose_timeout_s: float
    lost: tuple[str, ...]
    robots: tuple[TrackedRobot, ...]

    def to_json(self, dt: float) -> dict[str, Any]:
        """The ``tracking`` object of result.json, steps of ``dt`` as seconds."""
        return {"pose_timeout_s": self.pose_timeout_s, "lost": list(self.lost),
                "robots": [{"name": r.name, "lost": r.lost,
                            "lost_since_s": seconds(r.lost_since_step, dt),
                            "times_lost": r.times_lost} for r in self.robots]}


@dataclass(frozen=True)
class TrialRecord:
    """result.json: the outcome of one trial, its world and every robot's events.

    Times are kept as control steps of ``control_period_s``; :meth:`seconds` derives the
    seconds. ``robots_present`` (start-up only), ``counters`` (the arena node's) and
    ``tracking`` (rig mode) are None where the record has no such block.
    """

    success: bool
    reason: str
    failure: str  # the referee's one word for a failed trial; "" on success
    phase: Phase
    seed: int
    mode: ArenaMode
    timing: Timing
    sensing: Sensing
    finish_step: int | None  # T_f; None unless the trial succeeded
    sim_step: int  # where the trial ended (or stood when interrupted)
    t_out_s: float
    control_period_s: float
    image_period_s: float
    interrupted: bool
    arena: ArenaConfig
    attractive: PheromoneConfig
    repellent: PheromoneConfig
    species: tuple[SpeciesConfig, ...]
    robots: tuple[RobotResult, ...]
    goals: tuple[GoalResult, ...]
    robots_present: tuple[str, ...] | None = None
    counters: ArenaCounters | None = None
    tracking: Tracking | None = None

    def seconds(self, step: int | None) -> float | None:
        """Sim time (s) of control step ``step`` as result.json writes it; None for never."""
        return seconds(step, self.control_period_s)

    @property
    def finishing_time_s(self) -> float | None:
        """T_f (s): when every goal held exactly one finished robot; None on a failure."""
        return self.seconds(self.finish_step)

    @property
    def sim_time_s(self) -> float:
        """Sim time (s) at which the trial ended."""
        return round(self.sim_step * self.control_period_s, 9)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of result.json, keys in the schema's order."""
        s = self.seconds
        out: dict[str, Any] = {
            "success": self.success, "reason": self.reason, "failure": self.failure,
            "phase": self.phase, "seed": self.seed, "mode": self.mode.value,
            "timing": self.timing.value, "sensing": self.sensing.value,
            "finishing_time_s": self.finishing_time_s, "sim_time_s": self.sim_time_s,
            "t_out_s": self.t_out_s, "control_period_s": self.control_period_s,
            "image_period_s": self.image_period_s, "interrupted": self.interrupted,
            "arena": to_plain(self.arena),
            "pheromones": {"attractive": to_plain(self.attractive),
                           "repellent": to_plain(self.repellent),
                           "species": to_plain(self.species)},
            "robots": [{"name": r.name, "state": r.state, "stop_time_s": s(r.stop_step),
                        "release_time_s": s(r.release_step), "position": list(r.position),
                        "heading": r.heading, "goal": r.goal, "released": r.released,
                        "responsive": r.responsive, "lost_time_s": s(r.lost_step),
                        "rejoined_time_s": s(r.rejoin_step)} for r in self.robots],
            "goals": [{"position": list(g.position), "occupants": list(g.occupants)}
                      for g in self.goals],
        }
        if self.robots_present is not None:
            out["robots_present"] = list(self.robots_present)
        if self.counters is not None:
            c = self.counters
            out.update({"wall_time_s": c.wall_time_s, "real_time_factor": c.real_time_factor,
                        "late_commands": c.late_commands, "resent_readings": c.resent_readings,
                        "rejected_messages": dict(c.rejected_messages)})
        if self.tracking is not None:
            out["tracking"] = self.tracking.to_json(self.control_period_s)
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> TrialRecord:
        """The record of a result.json object.

        Records written before ``image_period_s``, ``species`` and ``rejoined_time_s``
        existed read as the world's defaults (1 s, none, never).

        Raises:
            KeyError: a field is missing (the exception names it).
            TypeError, ValueError: a field has a value outside the schema.
        """
        success = bool(data["success"])
        finishing_time_s = data["finishing_time_s"]  # checked first: what a summary needs
        dt = float(data["control_period_s"])
        pheromones = data["pheromones"]
        counters = None
        if "wall_time_s" in data:
            counters = ArenaCounters(
                float(data["wall_time_s"]), float(data["real_time_factor"]),
                int(data["late_commands"]), int(data["resent_readings"]),
                {str(k): int(v) for k, v in data["rejected_messages"].items()})
        tracking = None
        if "tracking" in data:
            block = data["tracking"]
            tracking = Tracking(float(block["pose_timeout_s"]), tuple(block["lost"]), tuple(
                TrackedRobot(str(r["name"]), bool(r["lost"]), _step(r["lost_since_s"], dt),
                             int(r["times_lost"])) for r in block["robots"]))
        return cls(
            success=success, reason=str(data["reason"]), failure=str(data["failure"]),
            phase=_one_of(data["phase"], PHASES, "phase"), seed=int(data["seed"]),
            mode=ArenaMode(data["mode"]), timing=Timing(data["timing"]),
            sensing=Sensing(data["sensing"]), finish_step=_step(finishing_time_s, dt),
            sim_step=_required_step(data["sim_time_s"], dt), t_out_s=float(data["t_out_s"]),
            control_period_s=dt, image_period_s=float(data.get("image_period_s", 1.0)),
            interrupted=bool(data["interrupted"]),
            arena=from_mapping(ArenaConfig, data["arena"], "arena"),
            attractive=from_mapping(PheromoneConfig, pheromones["attractive"],
                                    "pheromones.attractive"),
            repellent=from_mapping(PheromoneConfig, pheromones["repellent"],
                                   "pheromones.repellent"),
            species=tuple(from_mapping(SpeciesConfig, one, f"pheromones.species[{i}]")
                          for i, one in enumerate(pheromones.get("species", []))),
            robots=tuple(RobotResult(
                name=str(r["name"]), state=_one_of(r["state"], ROBOT_STATES, "state"),
                stop_step=_step(r["stop_time_s"], dt),
                release_step=_step(r["release_time_s"], dt),
                position=_xy(r["position"]), heading=float(r["heading"]),
                goal=None if r["goal"] is None else int(r["goal"]),
                released=bool(r["released"]), responsive=bool(r["responsive"]),
                lost_step=_step(r.get("lost_time_s"), dt),
                rejoin_step=_step(r.get("rejoined_time_s"), dt)) for r in data["robots"]),
            goals=tuple(GoalResult(_xy(g["position"]), tuple(map(str, g["occupants"])))
                        for g in data["goals"]),
            robots_present=(tuple(map(str, data["robots_present"]))
                            if "robots_present" in data else None),
            counters=counters, tracking=tracking)


def _one_of(value: object, allowed: tuple[str, ...], what: str) -> Any:
    if value not in allowed:
        raise ValueError(f"{what} {value!r}: expected one of {', '.join(allowed)}")
    return value


def _required_step(time_s: object, dt: float) -> int:
    step = _step(time_s, dt)
    if step is None:
        raise TypeError(f"time {time_s!r}: expected a number of seconds")
    return step


def _xy(value: Any) -> tuple[float, float]:
    x, y = value
    return float(x), float(y)


def trial_record(sim: Simulation, trial: int = 0, *, interrupted: bool = False,
                 phase: str = "trial", stopped: str | None = None,
                 robots_present: tuple[str, ...] | None = None,
                 counters: ArenaCounters | None = None,
                 tracking: Tracking | None = None) -> TrialRecord:
    """The result.json record of trial ``trial`` of ``sim``.

    ``phase`` (one of :data:`PHASES`) is where the run was when it ended; ``stopped`` is why
    a trial that never began ended (a start-up timeout), which then fails with failure
    ``start-up``.
    """
    where: Phase = _one_of(phase, PHASES, "phase")
    cfg = sim.config
    verdict = sim.verdict(trial)
    success = bool(sim.success[trial]) and not interrupted and stopped is None
    if interrupted:
        reason, failure = _INTERRUPTED_IN[where], "interrupted"
    elif stopped is not None:
        reason, failure = stopped, "start-up"
    else:
        reason, failure = verdict.reason, "" if success else verdict.failure
    assigned = sim.assigned()[trial]
    robots = []
    for i in range(cfg.robots.count):
        state: RobotState
        if not sim.responsive[trial, i]:
            state = "unresponsive"
        elif sim.released[trial, i]:
            state = "released"
        elif sim.zero[trial, i] and sim.stop_step[trial, i] >= 0:
            state = "stopped"
        else:
            state = "moving"
        x, y, heading = (float(v) for v in sim.poses[trial, i])
        robots.append(RobotResult(
            name=robot_name(i + 1), state=state,
            stop_step=_never(int(sim.stop_step[trial, i])),
            release_step=_never(int(sim.release_step[trial, i])),
            position=(x, y), heading=heading,
            goal=int(assigned[i]) if assigned[i] >= 0 else None,
            released=bool(sim.released[trial, i]), responsive=bool(sim.responsive[trial, i]),
            lost_step=_never(int(sim.lost_step[trial, i])),
            rejoin_step=_never(int(sim.rejoin_step[trial, i]))))
    goals = tuple(GoalResult((float(sim.goals[trial, g, 0]), float(sim.goals[trial, g, 1])),
                             tuple(robot_name(i + 1) for i in verdict.occupants[g]))
                  for g in range(sim.goals.shape[1]))
    finished = bool(sim.finished[trial])
    return TrialRecord(
        success=success, reason=reason, failure=failure, phase=where,
        seed=sim.seeds[trial], mode=cfg.trial.mode, timing=cfg.trial.timing,
        sensing=cfg.trial.sensing,
        finish_step=_never(int(sim.finish_step[trial])) if success else None,
        sim_step=int(sim.finish_step[trial]) if finished else int(sim.step),
        t_out_s=cfg.trial.t_out_s, control_period_s=cfg.dt,
        image_period_s=cfg.trial.image_period_s, interrupted=interrupted, arena=cfg.arena,
        attractive=cfg.attractive, repellent=cfg.repellent, species=cfg.species,
        robots=tuple(robots), goals=goals, robots_present=robots_present, counters=counters,
        tracking=tracking)


def write(record: TrialRecord, out_dir: Path) -> Path:
    """Write ``result.json`` atomically into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "result.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record.to_json(), indent=2, allow_nan=False) + "\n",
                   encoding="utf-8")
    tmp.replace(path)
    return path


def load(path: Path) -> TrialRecord:
    """Read a result.json (or the one in run directory ``path``).

    Raises:
        OSError, json.JSONDecodeError: the file cannot be read as JSON.
        ResultError: it is not a record of this schema (naming the file and the field).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "result.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    try:
        if not isinstance(data, Mapping):
            raise TypeError(f"{str(path)!r} holds {type(data).__name__}: expected an object")
        return TrialRecord.from_json(cast(Mapping[str, Any], data))
    except (KeyError, TypeError, ValueError, ConfigError) as err:
        raise ResultError(f"{str(path)!r} is not a result.json of this schema "
                          f"(docs/interfaces.md): missing or malformed {err}") from err


def reproducible_part(record: Mapping[str, Any]) -> dict[str, Any]:
    """A result.json object without its wall-clock fields (what equal seeds must
    reproduce)."""
    return {k: v for k, v in record.items() if k not in WALL_CLOCK_FIELDS}


def summary_lines(record: TrialRecord, out_dir: str | None = None) -> list[str]:
    """A human summary of a result record."""
    outcome = "SUCCESS" if record.success else "FAILURE"
    t_f = record.finishing_time_s
    lines = [f"{outcome}: {record.reason}",
             f"seed {record.seed}, {record.timing.value}, {len(record.robots)} robots, "
             f"sim time {record.sim_time_s:.1f} s of T_out {record.t_out_s:.0f} s"
             + (f", finishing time T_f = {t_f:.1f} s" if t_f is not None else "")]
    for robot in record.robots:
        goal = "no goal" if robot.goal is None else f"goal {robot.goal}"
        stop = record.seconds(robot.stop_step)
        when = f" at {stop:.1f} s" if stop is not None else ""
        lines.append(f"  {robot.name:>9}: {robot.state:<12} {goal}{when}")
    if record.counters is not None:
        lines.append(f"wall time {record.counters.wall_time_s:.1f} s, real-time factor "
                     f"{record.counters.real_time_factor:.1f}x")
    if out_dir:
        lines.append(f"run directory: {out_dir}")
    return lines
