"""``colcos-sweep``: the paper's experiments (or a YAML grid) over many seeded trials."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from colcos_interfaces_py import world as world_config
from colcos_experiments import figures
from colcos_experiments.experiments import EXPERIMENTS, custom_points, paper_points
from colcos_experiments.sweep import Progress, default_workers, run_points, write_outputs
from colcos_interfaces_py.errors import InterfaceError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colcos-sweep", description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=EXPERIMENTS, help="ablation (Fig. 9), swarm-size "
                   "(Fig. 10a), diffusion (Fig. 10c), paper (all three) or custom (--spec)")
    p.add_argument("--trials", type=int, default=100, help="trials per point (default 100)")
    p.add_argument("--seed", type=int, default=1, help="base seed: trial k's seed is drawn "
                   "from (seed, k), the same at every point, independent across base seeds "
                   "(trials.csv lists each; default 1)")
    p.add_argument("--out", type=Path, help="output directory (default runs/sweep-<name>-<time>)")
    p.add_argument("--workers", type=int, default=default_workers(),
                   help="worker processes for the batch engine (default: the CPU count)")
    p.add_argument("--engine", choices=("batch", "ros"), default="batch",
                   help="batch (fast, in-process) or ros (every trial a multi-process "
                   "deployment via scripts/deploy.sh; slow, for validation)")
    p.add_argument("--spec", type=Path, help="custom: YAML with base: {key: value} and "
                   "grid: {dotted.key: [values]}")
    p.add_argument("--config", type=Path, help="base world YAML (default: the paper's)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.trials < 1:
        print(f"colcos-sweep: --trials {args.trials}: expected >= 1", file=sys.stderr)
        return 2
    if args.seed < 0:
        print(f"colcos-sweep: --seed {args.seed}: expected >= 0", file=sys.stderr)
        return 2
    try:
        base = world_config.load(args.config)
        if args.experiment == "custom":
            if args.spec is None:
                raise InterfaceError("custom needs --spec FILE")
            points = custom_points(args.spec, base)
        else:
            points = paper_points(args.experiment, base)
    except InterfaceError as err:
        print(f"colcos-sweep: {err}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / f"sweep-{args.experiment}-{time.strftime('%Y%m%d-%H%M%S')}"
    total = len(points) * args.trials
    print(f"colcos-sweep: {args.experiment}, {len(points)} points x {args.trials} trials, "
          f"{args.engine} engine, {args.workers} workers -> {out}", file=sys.stderr)
    bar = Progress(total, args.experiment)
    start = time.monotonic()
    try:
        rows = run_points(points, args.trials, args.seed, args.workers, args.engine, out,
                          bar.add)
    except InterfaceError as err:
        print(f"\ncolcos-sweep: {err}", file=sys.stderr)
        return 1
    meta = {"experiment": args.experiment, "trials_per_point": args.trials,
            "seed": args.seed, "engine": args.engine,
            "wall_time_s": round(time.monotonic() - start, 2)}
    summary = write_outputs(points, rows, out, meta)
    if not args.no_figures:
        figures.draw(summary, rows, out / "figures")
    for p in summary["points"]:
        t_f = p["t_f"]["mean"]
        print(f"{p['experiment']:>10} {json.dumps(p['params']):<40} S_r {p['success_rate']:.2f} "
              f"[{p['wilson_95'][0]:.2f}, {p['wilson_95'][1]:.2f}]  T_f mean "
              + (f"{t_f:.1f} s" if t_f is not None else "-"))
    print(f"wrote {out / 'trials.csv'}, {out / 'summary.json'}"
          + ("" if args.no_figures else f", {out / 'figures'}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
