"""The paper sweep on a local Dask cluster against the same number of local worker processes.

    .venv/bin/python bench/bench_cluster.py                # 2 workers, 100 trials (~2-4 min)
    .venv/bin/python bench/bench_cluster.py --workers 2 --trials 20

Both runs happen in this one process, alternately (local, Dask, local, Dask, ...), so that a
shared machine's load falls on both alike; the ratio Dask / local of the best times is what
counts (goal: at most 1.2). The Dask time includes starting and closing the cluster, as a
user's ``colcos-sweep paper --cluster local:W`` pays it. Results: bench/README.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from colcos_experiments.experiments import paper_points
from colcos_experiments.sweep import TrialRow, run_points
from colcos_interfaces_py import world as world_config


def _commit() -> str:
    done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, cwd=Path(__file__).resolve().parent)
    return done.stdout.strip() or "unknown"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2, help="local workers and Dask workers")
    p.add_argument("--trials", type=int, default=100, help="trials per point")
    p.add_argument("--repeats", type=int, default=2, help="runs of each (best counts)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    points = paper_points("paper", world_config.load(None))
    print(f"paper sweep, {len(points)} points x {args.trials} trials, {args.workers} workers; "
          f"{platform.node()}, {os.cpu_count()} CPUs, commit {_commit()}, "
          f"{time.strftime('%Y-%m-%d')}", flush=True)
    best = {"local": float("inf"), "dask": float("inf")}
    rows: dict[str, list[TrialRow]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for name, cluster in (("local", None), ("dask", f"local:{args.workers}")):
                start = time.perf_counter()
                rows[name] = run_points(points, args.trials, args.seed, args.workers,
                                        "batch", Path(tmp), cluster=cluster)
                took = time.perf_counter() - start
                best[name] = min(best[name], took)
                print(f"  run {repeat + 1} {name:>5}: {took:6.1f} s", flush=True)
    if rows["local"] != rows["dask"]:
        print("the Dask rows differ from the local rows", file=sys.stderr)
        return 1
    ratio = best["dask"] / best["local"]
    print(f"best: local {best['local']:.1f} s, Dask {best['dask']:.1f} s; "
          f"ratio Dask / local {ratio:.2f} (goal <= 1.2); rows identical")
    return 0


if __name__ == "__main__":
    sys.exit(main())
