"""Run sweep points, trial by trial seed, in the batch engine or the ROS system."""

from __future__ import annotations

import csv
import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any


from colcos_experiments import engine
from colcos_interfaces_py.world import WorldConfig
from colcos_experiments.errors import SweepError
from colcos_experiments.experiments import Point
from colcos_experiments.stats import summarise
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.seeding import trial_seeds

CHUNK = 100  # trials per batch-engine call (a batch runs until its slowest trial ends)
ROOT = Path(__file__).resolve().parents[2]


def batch_outcomes(config: WorldConfig, seeds: Sequence[int]) -> list[dict[str, Any]]:
    """Per seed: success, finishing time, failure and reason, from one batch-engine run."""
    sim = engine.run(config, seeds).sim
    outcomes = []
    for b, seed in enumerate(sim.seeds):
        verdict = sim.verdict(b)
        success = bool(sim.success[b])
        outcomes.append({"seed": seed, "success": success,
                         "t_f": round(sim.finish_step[b] * config.dt, 9) if success else None,
                         "failure": verdict.failure, "reason": verdict.reason})
    return outcomes


def batch_rows(point: Point, seeds: Sequence[int]) -> list[dict[str, Any]]:
    """Trial rows of ``seeds`` at ``point``, from one batch-engine run."""
    return [_row(point, **o) for o in batch_outcomes(point.config, seeds)]


def _row(point: Point, seed: int, success: bool, t_f: float | None, failure: str,
         reason: str) -> dict[str, Any]:
    """One trials.csv row."""
    return {"experiment": point.experiment, **point.params, "seed": seed, "success": success,
            "finishing_time_s": t_f, "failure": "" if success else failure, "reason": reason}


def ros_rows(point: Point, seeds: Sequence[int], out: Path) -> list[dict[str, Any]]:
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
            record = json.loads((run_dir / "result.json").read_text())
            rows.append(_row(point, seed, record["success"], record["finishing_time_s"],
                             record["failure"], record["reason"]))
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


def run_points(points: Sequence[Point], trials: int, seed: int, workers: int,
               engine_name: str, out: Path,
               progress: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """All trial rows: trial k of every point uses the seed ``trial_seeds(seed, trials)[k]``
    (common seeds across points, independent sets across base seeds)."""
    seeds = trial_seeds(seed, trials)
    results: dict[tuple[int, int], list[dict[str, Any]]] = {}
    if engine_name == "ros":
        for i, point in enumerate(points):
            for k, s in enumerate(seeds):
                results[(i, k)] = ros_rows(point, [s], out)
                if progress:
                    progress(1)
    else:
        # Points with the same world (e.g. N = 6 in every paper experiment) run once.
        worlds = list(dict.fromkeys(p.config for p in points))
        # Largest worlds first, so that two workers finish at about the same time.
        order = sorted(range(len(worlds)), key=lambda w: -worlds[w].robots.count)
        tasks = [(w, k) for w in order for k in range(0, trials, CHUNK)]
        outcomes: dict[tuple[int, int], list[dict[str, Any]]] = {}

        def done(task: tuple[int, int], got: list[dict[str, Any]]) -> None:
            outcomes[task] = got
            if progress:
                progress(len(got) * sum(p.config == worlds[task[0]] for p in points))
        if workers <= 1:
            for w, k in tasks:
                done((w, k), batch_outcomes(worlds[w], seeds[k:k + CHUNK]))
        else:
            ctx = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = {pool.submit(batch_outcomes, worlds[w], seeds[k:k + CHUNK]): (w, k)
                           for w, k in tasks}
                for future in as_completed(futures):
                    done(futures[future], future.result())
        for i, point in enumerate(points):
            w = worlds.index(point.config)
            for k in range(0, trials, CHUNK):
                results[(i, k)] = [_row(point, **o) for o in outcomes[(w, k)]]
    return [row for key in sorted(results) for row in results[key]]


def write_outputs(points: Sequence[Point], rows: list[dict[str, Any]], out: Path,
                  meta: dict[str, Any]) -> dict[str, Any]:
    """Write trials.csv and summary.json; return the summary."""
    out.mkdir(parents=True, exist_ok=True)
    columns: list[str] = ["experiment"]
    for point in points:
        columns += [k for k in point.params if k not in columns]
    columns += ["seed", "success", "finishing_time_s", "failure", "reason"]
    with open(out / "trials.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    summary = {**meta, "points": []}
    for point in points:
        mine = [r for r in rows if r["experiment"] == point.experiment
                and all(r.get(k) == v for k, v in point.params.items())]
        summary["points"].append({"experiment": point.experiment, "params": point.params,
                                  **summarise(mine)})
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)))


__all__ = ["Progress", "WorldConfig", "batch_rows", "default_workers", "ros_rows",
           "run_points", "write_outputs"]
