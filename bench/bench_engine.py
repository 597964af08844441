"""Batch-engine benchmark: speed against the per-robot loop, scaling with N, the paper sweep.

    .venv/bin/python bench/bench_engine.py            # loop ratio and scaling curve (~1 min)
    .venv/bin/python bench/bench_engine.py --sweep    # also the whole paper sweep (~25 s more)

Timings on a shared machine mean little alone, so every figure is printed as a ratio
against a baseline measured in the same run, and every timing is the best of three runs. Results: bench/README.md.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import LoopWorld  # noqa: E402
from scale import scaled_world  # noqa: E402

from colcos_interfaces_py import world as world_config  # noqa: E402
from colcos_experiments import engine  # noqa: E402
from colcos_interfaces_py.settings import replace_path  # noqa: E402
from colcos_interfaces_py.spec import DEFAULT_SPEC  # noqa: E402


def robot_steps(run: engine.BatchRun) -> int:
    """Robot-steps the engine computed (each trial counts until it finished)."""
    sim = run.sim
    return int(((sim.finish_step + 1) * sim.config.robots.count).sum())


REPEATS = 3  # every timing is the best of this many runs (the machine is shared)


def loop_rate(config: world_config.WorldConfig, seed: int, steps: int) -> tuple[float, float]:
    """(robot-steps per second of the per-robot loop, max |pose - engine| after ``steps``)."""
    best = float("inf")
    for _ in range(REPEATS):
        start = time.perf_counter()  # set-up included, as in engine_rate
        loop = LoopWorld(config, seed, DEFAULT_SPEC)
        for _ in range(steps):
            loop.step()
        best = min(best, time.perf_counter() - start)
    rate = steps * config.robots.count / best
    reference = engine.run(replace_path(config, "trial.t_out_s", steps * config.dt, "world"),
                           [seed], record=True).trajectory
    gap = float(np.abs(loop.poses()[:, :2] - reference[steps, 0, :, :2]).max()) if \
        reference.shape[0] > steps else float("nan")
    return rate, gap


class _FirstStep:
    """Progress callback that notes when the first step ended."""

    def __init__(self) -> None:
        self.at = float("nan")

    def __call__(self, _sim: object) -> None:
        if self.at != self.at:
            self.at = time.perf_counter()


def engine_rate(config: world_config.WorldConfig, trials: int,
                steps: int) -> tuple[float, float]:
    """Robot-steps per second of ``engine.run`` on ``trials`` trials: set-up included (the
    placements and every robot's random generator), and from the end of the first step on."""
    cfg = replace_path(config, "trial.t_out_s", steps * config.dt, "world")
    best = best_steps = float("inf")
    for _ in range(REPEATS):
        first = _FirstStep()
        start = time.perf_counter()
        run = engine.run(cfg, list(range(1, trials + 1)), progress=first)
        end = time.perf_counter()
        best, best_steps = min(best, end - start), min(best_steps, end - first.at)
    total = robot_steps(run)
    return total / best, (total - trials * cfg.robots.count) / best_steps


def _cpu_s() -> float:
    """CPU seconds used so far by this process and its finished children (the workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sweep", action="store_true", help="also time the paper sweep")
    parser.add_argument("--steps", type=int, default=150, help="control steps per timing")
    args = parser.parse_args()
    base = world_config.load(None)
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"{len(os.sched_getaffinity(0))} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}; load average {os.getloadavg()[0]:.2f}")

    print("\n1. Against the per-robot Python loop (paper world, N = 6, "
          f"{args.steps} steps of {base.dt} s)")
    loop, gap = loop_rate(base, 1, args.steps)
    print(f"   per-robot loop, 1 trial:       {loop:12.0f} robot-steps/s   (1.0x; its poses "
          f"differ from the engine's by {gap:.1e} m after {args.steps} steps)")
    for trials in (1, 10, 100, 400, 1000):
        rate, stepping = engine_rate(base, trials, args.steps)
        print(f"   batch engine, {trials:4d} trials:    {rate:12.0f} robot-steps/s   "
              f"({rate / loop:6.1f}x; {stepping / loop:6.1f}x without the set-up)")

    print("\n2. Scaling: N robots and N goals, arena grown by sqrt(N/10), ~1000 robots a step "
          "(trials = 1000 / N), analytic sensing")
    first = None
    for n in (10, 30, 100, 300, 1000):
        cfg = scaled_world(n, base)
        rate, _ = engine_rate(cfg, max(1, 1000 // n), min(args.steps, 100))
        cost = 1e6 / rate
        first = first or cost
        print(f"   N = {n:4d}  grid {cfg.goals.grid[0]:2d} x {cfg.goals.grid[1]:2d}  arena "
              f"{cfg.arena.width_m:5.2f} x {cfg.arena.height_m:5.2f} m: {cost:6.2f} us per "
              f"robot-step ({cost / first:4.2f}x of N = 10)")

    if args.sweep:
        from colcos_experiments import cli
        print("\n3. The whole paper sweep (100 trials a point), default workers")
        with tempfile.TemporaryDirectory() as out:
            start, cpu = time.perf_counter(), _cpu_s()
            cli.main(["paper", "--out", out, "--no-figures"])
            wall, cpu = time.perf_counter() - start, _cpu_s() - cpu
            with open(Path(out) / "trials.csv", newline="") as f:
                rows = list(csv.DictReader(f))
        # Each trial ran until it ended: T_f if it succeeded, else (about) T_out.
        steps = sum((int(r["robots"]) if r.get("robots") else 6)
                    * (float(r["finishing_time_s"] or base.trial.t_out_s) / base.dt + 1)
                    for r in rows)
        print(f"   {len(rows)} trial rows, about {steps:.3g} robot-steps, in {wall:.1f} s wall "
              f"and {cpu:.1f} s of CPU ({steps / wall:.0f} robot-steps/s, "
              f"{steps / wall / loop:.0f}x the loop's rate; the loop would need about "
              f"{steps / loop / 3600:.1f} h)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
