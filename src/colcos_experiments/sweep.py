"""Run sweep points, trial by trial seed, in the batch engine or the ROS system."""

from __future__ import annotations

import csv
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from colcos_arena import result
from colcos_experiments import cluster as dask_cluster
from colcos_experiments import engine
from colcos_interfaces_py.world import WorldConfig
from colcos_experiments.errors import SweepError
from colcos_experiments.experiments import Point
from colcos_experiments.stats import PointSummary, summarise
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.seeding import trial_seeds

CHUNK = 100  # trials per batch-engine call (a batch runs until its slowest trial ends)
ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Outcome:
    """How one seeded trial ended: the referee's verdict and its finishing time."""

    seed: int
    success: bool
    finishing_time_s: float | None  # T_f; None on a failure
    failure: str  # the referee's one word for a failure
    reason: str


@dataclass(frozen=True)
class TrialRow:
    """One trial of a sweep point: a line of trials.csv."""

    experiment: str
    params: dict[str, Any]  # the point's (:attr:`Point.params`)
    seed: int
    success: bool
    finishing_time_s: float | None  # T_f; None on a failure
    failure: str  # "" on success
    reason: str

    @classmethod
    def of(cls, point: Point, outcome: Outcome) -> TrialRow:
        """The row of ``outcome``, a trial of ``point``."""
        return cls(point.experiment, point.params, outcome.seed, outcome.success,
                   outcome.finishing_time_s, "" if outcome.success else outcome.failure,
                   outcome.reason)

    def belongs_to(self, point: Point) -> bool:
        """Whether this is a trial of ``point``."""
        return self.experiment == point.experiment and all(
            self.params.get(k) == v for k, v in point.params.items())

    def cells(self) -> dict[str, str]:
        """The row as trials.csv holds it: its text in each of its columns."""
        return {"experiment": self.experiment, **{k: _cell(v) for k, v in self.params.items()},
                "seed": str(self.seed), "success": str(self.success),
                "finishing_time_s": _cell(self.finishing_time_s), "failure": self.failure,
                "reason": self.reason}

    @classmethod
    def from_cells(cls, cells: Mapping[str | None, str | None], points: Sequence[Point]
                   ) -> TrialRow | None:
        """The row a trials.csv line holds (:meth:`cells`), a trial of the first of
        ``points`` whose values it holds; None for a line cut short or of no point."""
        if None in cells.values() or cells.get("success") not in ("True", "False"):
            return None
        point = next((p for p in points if cells["experiment"] == p.experiment and all(
            cells.get(k) == _cell(v) for k, v in p.params.items())), None)
        if point is None:
            return None
        t_f = cells["finishing_time_s"]
        return cls.of(point, Outcome(int(str(cells["seed"])), cells["success"] == "True",
                                     float(t_f) if t_f else None, str(cells["failure"]),
                                     str(cells["reason"])))


def _cell(value: object) -> str:
    """A value as trials.csv holds it (None as an empty cell)."""
    return "" if value is None else str(value)


def batch_outcomes(config: WorldConfig, seeds: Sequence[int]) -> list[Outcome]:
    """Per seed: success, finishing time, failure and reason, from one batch-engine run."""
    sim = engine.run(config, seeds).sim
    outcomes = []
    for b, seed in enumerate(sim.seeds):
        verdict = sim.verdict(b)
        success = bool(sim.success[b])
        outcomes.append(Outcome(seed, success,
                                round(sim.finish_step[b] * config.dt, 9) if success else None,
                                verdict.failure, verdict.reason))
    return outcomes


def batch_rows(point: Point, seeds: Sequence[int]) -> list[TrialRow]:
    """Trial rows of ``seeds`` at ``point``, from one batch-engine run."""
    return [TrialRow.of(point, o) for o in batch_outcomes(point.config, seeds)]


def ros_rows(point: Point, seeds: Sequence[int], out: Path) -> list[TrialRow]:
    """Trial rows of ``seeds`` at ``point``, each a full multi-process deployment."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        world = Path(tmp) / "world.yaml"
        world_config.save(point.config, world)
        for seed in seeds:
            run_dir = out / "ros-runs" / f"{point.experiment}-{_slug(point)}-seed{seed}"
            done = subprocess.run(
                [str(ROOT / "scripts" / "deploy.sh"), "--config", str(world), "--seed",
                 str(seed), "--out", str(run_dir)], capture_output=True, text=True)
            if done.returncode != 0:
                raise SweepError(f"deployment {run_dir} failed with status {done.returncode}; "
                                 f"see {run_dir / 'logs'}")
            record = result.load(run_dir)
            rows.append(TrialRow.of(point, Outcome(seed, record.success,
                                                   record.finishing_time_s, record.failure,
                                                   record.reason)))
    return rows


def _slug(point: Point) -> str:
    return "-".join(f"{k}{v}" for k, v in point.params.items()).replace(" ", "")


class Progress:
    """A progress bar on stderr (a line per 10 % when stderr is not a terminal)."""

    def __init__(self, total: int, label: str) -> None:
        self.total, self.label, self.done = total, label, 0
        self.start = time.monotonic()
        self.tty = sys.stderr.isatty()
        self.last_decile = -1

    def add(self, n: int) -> None:
        self.done += n
        frac = self.done / self.total
        elapsed = time.monotonic() - self.start
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        line = (f"{self.label} [{bar}] {self.done}/{self.total} trials, {elapsed:.1f} s, "
                f"about {eta:.0f} s left")
        if self.tty:
            print("\r" + line, end="" if self.done < self.total else "\n", file=sys.stderr,
                  flush=True)
        elif int(frac * 10) > self.last_decile:
            self.last_decile = int(frac * 10)
            print(line, file=sys.stderr, flush=True)


def columns(points: Sequence[Point]) -> list[str]:
    """The columns of trials.csv for these points."""
    cols: list[str] = ["experiment"]
    for point in points:
        cols += [k for k in point.params if k not in cols]
    return cols + ["seed", "success", "finishing_time_s", "failure", "reason"]


class TrialLog:
    """trials.csv as the sweep goes: rows appended as each batch of trials finishes, flushed
    and fsync'd, so that an interrupted sweep keeps every finished trial."""

    def __init__(self, path: Path, points: Sequence[Point], rows: Sequence[TrialRow] = ()
                 ) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.file = open(path, "w", newline="", encoding="utf-8")  # noqa: SIM115
        self.writer = csv.DictWriter(self.file, fieldnames=columns(points), restval="")
        self.writer.writeheader()
        self.append(rows)

    def append(self, rows: Sequence[TrialRow]) -> None:
        for row in rows:
            self.writer.writerow(row.cells())
        self.file.flush()
        os.fsync(self.file.fileno())

    def close(self) -> None:
        self.file.close()


def read_rows(path: Path, points: Sequence[Point]) -> list[TrialRow]:
    """The finished trials of a trials.csv (as written by :class:`TrialLog`), as rows of the
    matching points; a line cut short by an interruption, or of no point, is left out."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(csv.DictReader(f))
    except OSError as err:
        raise SweepError(f"cannot read {str(path)!r}: {err}") from err
    return [row for line in lines if (row := TrialRow.from_cells(line, points)) is not None]


def run_points(points: Sequence[Point], trials: int, seed: int, workers: int,
               engine_name: str, out: Path,
               progress: Callable[[int], None] | None = None,
               done_rows: Sequence[TrialRow] = (),
               on_rows: Callable[[list[TrialRow]], None] | None = None,
               cluster: str | None = None) -> list[TrialRow]:
    """All trial rows, point by point in trial order: trial k of every point uses the seed
    ``trial_seeds(seed, trials)[k]`` (common seeds across points, independent sets across
    base seeds). Trials in ``done_rows`` (a resumed sweep's) are not run again; ``on_rows``
    gets the rows of each batch as it finishes. With ``cluster`` (``tcp://HOST:PORT`` or
    ``local:W``, see :mod:`colcos_experiments.cluster`) the batch engine's batches run on
    that Dask cluster instead of ``workers`` local processes, giving the same rows."""
    on_cluster = cluster_spec(cluster, engine_name)
    seeds = trial_seeds(seed, trials)
    found: dict[tuple[int, int], TrialRow] = {}  # (point, seed) -> row
    for row in done_rows:
        for j, point in enumerate(points):
            if row.belongs_to(point):
                found[(j, row.seed)] = row

    def keep(rows: list[TrialRow], point_index: list[int]) -> None:
        for row, j in zip(rows, point_index):
            found[(j, row.seed)] = row
        if on_rows is not None and rows:
            on_rows(rows)

    if engine_name == "ros":
        for i, point in enumerate(points):
            for s in seeds:
                if (i, s) in found:
                    continue
                keep(ros_rows(point, [s], out), [i])
                if progress:
                    progress(1)
    else:
        # Points with the same world (e.g. N = 6 in every paper experiment) run once.
        worlds = list(dict.fromkeys(p.config for p in points))
        sharing = [[i for i, p in enumerate(points) if p.config == w] for w in worlds]
        # Largest worlds first, so that two workers finish at about the same time.
        order = sorted(range(len(worlds)), key=lambda w: -worlds[w].robots.count)
        todo = {w: [s for s in seeds if not all((i, s) in found for i in sharing[w])]
                for w in order}
        tasks = [(w, todo[w][k:k + CHUNK]) for w in order for k in range(0, len(todo[w]), CHUNK)]

        def done(w: int, got: list[Outcome]) -> None:
            rows: list[TrialRow] = []
            index: list[int] = []
            for i in sharing[w]:
                rows += [TrialRow.of(points[i], o) for o in got]
                index += [i] * len(got)
            keep(rows, index)
            if progress:
                progress(len(got) * len(sharing[w]))
        if on_cluster is not None:
            with dask_cluster.client(on_cluster) as c:
                for t, got in dask_cluster.map_unordered(
                        c, batch_outcomes, [(worlds[w], chunk) for w, chunk in tasks]):
                    done(tasks[t][0], got)
        elif workers <= 1:
            for w, chunk in tasks:
                done(w, batch_outcomes(worlds[w], chunk))
        else:
            pool = multiprocessing.get_context("fork").Pool(workers, initializer=_worker_signals)
            try:
                jobs = [(t, worlds[w], chunk) for t, (w, chunk) in enumerate(tasks)]
                for t, got in pool.imap_unordered(_batch_task, jobs):
                    done(tasks[t][0], got)
                pool.close()
            finally:  # an interruption stops the batches still running
                pool.terminate()
                pool.join()
    return [found[(i, s)] for i in range(len(points)) for s in seeds]


def _worker_signals() -> None:
    """A worker leaves Ctrl-C to the sweep, which stops it (SIGTERM) when interrupted."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _batch_task(task: tuple[int, WorldConfig, list[int]]) -> tuple[int, list[Outcome]]:
    t, config, seeds = task
    return t, batch_outcomes(config, seeds)


def cluster_spec(cluster: str | None, engine_name: str) -> dask_cluster.ClusterSpec | None:
    """The parsed ``--cluster`` value (None without one); the ros engine refuses one."""
    if cluster is None:
        return None
    if engine_name == "ros":
        raise SweepError(f"--cluster {cluster}: runs the batch engine only; the ros engine "
                         "deploys every trial on this machine (give --workers, or --engine "
                         "batch)")
    return dask_cluster.parse(cluster)


def point_summary(point: Point, rows: Sequence[TrialRow]) -> PointSummary:
    """The summary of ``point`` over its trial ``rows`` (an entry of summary.json's points)."""
    return {"experiment": point.experiment, "params": point.params, **summarise(rows)}


def write_outputs(points: Sequence[Point], rows: Sequence[TrialRow], out: Path,
                  meta: Mapping[str, object]) -> list[PointSummary]:
    """Write trials.csv (in point and trial order, atomically) and summary.json (``meta`` and
    the points' summaries); return the points' summaries."""
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "trials.csv.tmp"
    log = TrialLog(tmp, points, rows)
    log.close()
    tmp.replace(out / "trials.csv")
    summaries = [point_summary(p, [r for r in rows if r.belongs_to(p)]) for p in points]
    summary = {**meta, "points": summaries}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summaries


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)))


__all__ = ["Outcome", "Progress", "TrialRow", "WorldConfig", "batch_rows", "cluster_spec",
           "default_workers", "point_summary", "read_rows", "ros_rows", "run_points",
           "write_outputs"]
