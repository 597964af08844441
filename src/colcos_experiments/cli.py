"""``colcos-sweep``: the paper's experiments (or a YAML grid) over many seeded trials."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from colcos_experiments import figures
from colcos_experiments.errors import SweepError
from colcos_experiments.experiments import EXPERIMENTS, Point, custom_points, paper_points
from colcos_experiments.sweep import (
    Progress,
    TrialLog,
    cluster_spec,
    default_workers,
    read_rows,
    run_points,
    write_outputs,
)
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.errors import InterfaceError
from colcos_interfaces_py.interrupt import INTERRUPTED, sigterm_as_ctrl_c

SETTINGS = "sweep.json"  # in the output directory: what --resume runs again


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colcos-sweep", description=__doc__.splitlines()[0])
    p.add_argument("experiment", nargs="?", choices=EXPERIMENTS, help="ablation (Fig. 9), "
                   "swarm-size (Fig. 10a), diffusion (Fig. 10c), paper (all three) or custom "
                   "(--spec)")
    p.add_argument("--trials", type=int, default=100, help="trials per point (default 100)")
    p.add_argument("--seed", type=int, default=1, help="base seed: trial k's seed is drawn "
                   "from (seed, k), the same at every point, independent across base seeds "
                   "(trials.csv lists each; default 1)")
    p.add_argument("--out", type=Path, help="output directory (default runs/sweep-<name>-<time>)")
    p.add_argument("--workers", type=int, default=default_workers(),
                   help="worker processes for the batch engine (default: the CPU count)")
    p.add_argument("--cluster", metavar="tcp://HOST:PORT|local:W",
                   help="run the batch engine's batches on a Dask cluster: a running "
                   "scheduler's address, or local:W to start W worker processes on "
                   "127.0.0.1 (docs/cluster.md); --workers is then unused")
    p.add_argument("--engine", choices=("batch", "ros"), default="batch",
                   help="batch (fast, in-process) or ros (every trial a multi-process "
                   "deployment via scripts/deploy.sh; slow, for validation)")
    p.add_argument("--spec", type=Path, help="custom: YAML with base: {key: value} and "
                   "grid: {dotted.key: [values]}")
    p.add_argument("--config", type=Path, help="base world YAML (default: the paper's)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--resume", type=Path, metavar="DIR", help="finish the interrupted sweep "
                   "in DIR: its settings come from DIR/sweep.json, the trials already in "
                   "DIR/trials.csv are kept, only the missing ones run (give no experiment; "
                   "--workers, --cluster and --no-figures may be given)")
    return p


def _settings(args: argparse.Namespace) -> dict[str, object]:
    """What a sweep is, as DIR/sweep.json keeps it for --resume."""
    return {"experiment": args.experiment, "trials": args.trials, "seed": args.seed,
            "engine": args.engine,
            "spec": str(args.spec.resolve()) if args.spec else None,
            "config": str(args.config.resolve()) if args.config else None}


def _resumed(args: argparse.Namespace) -> None:
    """Fill ``args`` from ``args.resume``/sweep.json (the sweep to finish)."""
    given = [flag for flag, value, default in (
        ("an experiment", args.experiment, None), ("--trials", args.trials, 100),
        ("--seed", args.seed, 1), ("--engine", args.engine, "batch"),
        ("--spec", args.spec, None), ("--config", args.config, None),
        ("--out", args.out, None)) if value != default]
    if given:
        raise SweepError(f"--resume {str(args.resume)!r} takes the sweep's settings from "
                         f"{SETTINGS}; give none of them (got: {', '.join(given)})")
    path = args.resume / SETTINGS
    try:
        saved = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise SweepError(f"--resume {str(args.resume)!r}: cannot read {str(path)!r} ({err}); "
                         "expected the output directory of a colcos-sweep run") from err
    args.experiment, args.trials, args.seed = saved["experiment"], saved["trials"], saved["seed"]
    args.engine = saved["engine"]
    args.spec = Path(saved["spec"]) if saved["spec"] else None
    args.config = Path(saved["config"]) if saved["config"] else None
    args.out = args.resume


def _points(args: argparse.Namespace) -> list[Point]:
    base = world_config.load(args.config)
    if args.experiment == "custom":
        if args.spec is None:
            raise InterfaceError("custom needs --spec FILE")
        return custom_points(args.spec, base)
    return paper_points(args.experiment, base)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.resume is not None:
            _resumed(args)
        elif args.experiment is None:
            raise SweepError("expected an experiment (or --resume DIR)")
    except InterfaceError as err:
        print(f"colcos-sweep: {err}", file=sys.stderr)
        return 2
    if args.trials < 1:
        print(f"colcos-sweep: --trials {args.trials}: expected >= 1", file=sys.stderr)
        return 2
    if args.seed < 0:
        print(f"colcos-sweep: --seed {args.seed}: expected >= 0", file=sys.stderr)
        return 2
    try:
        on_cluster = cluster_spec(args.cluster, args.engine)
        where = on_cluster.describe() if on_cluster else f"{args.workers} workers"
    except InterfaceError as err:
        print(f"colcos-sweep: {err}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / f"sweep-{args.experiment}-{time.strftime('%Y%m%d-%H%M%S')}"
    try:
        points = _points(args)
        done = read_rows(out / "trials.csv", points) if args.resume is not None else []
    except InterfaceError as err:
        print(f"colcos-sweep: {err}", file=sys.stderr)
        return 2
    total = len(points) * args.trials
    print(f"colcos-sweep: {args.experiment}, {len(points)} points x {args.trials} trials, "
          f"{args.engine} engine, {where} -> {out}"
          + (f" (resumed: {len(done)} trials done)" if args.resume is not None else ""),
          file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    (out / SETTINGS).write_text(json.dumps(_settings(args), indent=2) + "\n", encoding="utf-8")
    log = TrialLog(out / "trials.csv", points, done)
    bar = Progress(total, args.experiment)
    if done:
        bar.add(len(done))
    start = time.monotonic()
    with sigterm_as_ctrl_c():
        try:
            rows = run_points(points, args.trials, args.seed, args.workers, args.engine,
                              out, bar.add, done_rows=done, on_rows=log.append,
                              cluster=args.cluster)
        except InterfaceError as err:
            print(f"\ncolcos-sweep: {err}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f"\ncolcos-sweep: interrupted with {bar.done} of {total} trials in "
                  f"{out / 'trials.csv'}; colcos-sweep --resume {out} runs the rest",
                  file=sys.stderr)
            return INTERRUPTED
        finally:
            log.close()
    meta = {"experiment": args.experiment, "trials_per_point": args.trials,
            "seed": args.seed, "engine": args.engine,
            "wall_time_s": round(time.monotonic() - start, 2)}
    summaries = write_outputs(points, rows, out, meta)
    if not args.no_figures:
        figures.draw(summaries, rows, out / "figures")
    for p in summaries:
        t_f = p["t_f"]["mean"]
        print(f"{p['experiment']:>10} {json.dumps(p['params']):<40} S_r {p['success_rate']:.2f} "
              f"[{p['wilson_95'][0]:.2f}, {p['wilson_95'][1]:.2f}]  T_f mean "
              + (f"{t_f:.1f} s" if t_f is not None else "-"))
    print(f"wrote {out / 'trials.csv'}, {out / 'summary.json'}"
          + ("" if args.no_figures else f", {out / 'figures'}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
