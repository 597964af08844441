"""``colcos-calibrate``: an Optuna search of the open parameters against the paper's trends.

Each candidate is scored by the sweep machinery (``run_points`` over the spec's points, built
on the candidate's world); the paper's trends are Optuna constraints and the spec's
objectives are minimised. The study lives in ``DIR/study.db`` (SQLite), so it resumes and
several processes may share it. Candidate k is drawn by a sampler seeded from
``(seed, k)`` with the k finished candidates as its history, so a study interrupted and
resumed draws what an uninterrupted one draws.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import optuna
from optuna.trial import FrozenTrial, Trial, TrialState

from colcos_experiments import calibration_report, calibration_spec
from colcos_experiments.calibration_score import Finalist, Scored, measures, violations
from colcos_experiments.calibration_spec import Param, Spec
from colcos_experiments.errors import SweepError
from colcos_experiments.sweep import (
    Progress,
    TrialLog,
    TrialRow,
    default_workers,
    point_summary,
    read_rows,
    run_points,
    write_outputs,
)
from colcos_interfaces_py import world as world_config
from colcos_interfaces_py.errors import InterfaceError
from colcos_interfaces_py.interrupt import INTERRUPTED, sigterm_as_ctrl_c

STUDY_DB = "study.db"
SETTINGS = "calibration.json"  # in DIR: the spec and the settings --resume must match
_SAMPLER_KEY = 3  # SeedSequence spawn key of the sampler streams (trials use 2)
_MAX_INVALID = 100  # candidates in a row whose world is refused before the study stops


def score(spec: Spec, params: dict[str, Any], trials: int, seed: int, workers: int,
          out: Path, cluster: str | None = None,
          progress: Callable[[int], None] | None = None,
          done_rows: Sequence[TrialRow] = (),
          on_rows: Callable[[list[TrialRow]], None] | None = None
          ) -> tuple[Scored, list[TrialRow]]:
    """Run the spec's points on the candidate's world; its score and the trial rows."""
    world = spec.world(params)
    points = spec.points(world)
    rows = run_points(points, trials, seed, workers, "batch", out, progress,
                      done_rows=done_rows, on_rows=on_rows, cluster=cluster)
    summaries = [point_summary(p, rows[i * trials:(i + 1) * trials])
                 for i, p in enumerate(points)]
    scored = Scored(summaries, measures(summaries), violations(summaries, spec.constraints),
                    [o.value(summaries, world.trial.t_out_s) for o in spec.objectives])
    return scored, rows


def sampler(spec: Spec, k: int, invalid: int = 0) -> optuna.samplers.BaseSampler:
    """The sampler that draws candidate ``k`` (after ``invalid`` refused draws)."""
    seed = int(np.random.SeedSequence(spec.seed, spawn_key=(_SAMPLER_KEY, k, invalid))
               .generate_state(1)[0])
    if spec.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=spec.startup_candidates,
                                      multivariate=True, constant_liar=False)


def suggest(trial: Trial, param: Param) -> Any:
    """Draw one open parameter of ``trial``."""
    if param.kind == "categorical":
        return trial.suggest_categorical(param.key, list(param.choices))
    if param.kind == "int":
        return trial.suggest_int(param.key, int(param.low), int(param.high),
                                 step=int(param.step or 1), log=param.log)
    return trial.suggest_float(param.key, param.low, param.high, step=param.step, log=param.log)


def open_study(spec: Spec, out: Path) -> optuna.Study:
    """The study in ``out/study.db`` (created if absent)."""
    storage = optuna.storages.RDBStorage(f"sqlite:///{(out / STUDY_DB).resolve()}",
                                         engine_kwargs={"connect_args": {"timeout": 120}})
    return optuna.create_study(storage=storage, study_name=spec.name, load_if_exists=True,
                               directions=["minimize"] * len(spec.objectives),
                               sampler=sampler(spec, 0))


def complete(study: optuna.Study) -> list[FrozenTrial]:
    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


def run_study(spec: Spec, study: optuna.Study, out: Path, workers: int,
              cluster: str | None = None, log: Callable[[str], None] | None = None) -> None:
    """Score candidates until the study holds ``spec.candidates`` finished ones."""
    refused = 0
    while (k := len(complete(study))) < spec.candidates:
        invalid = sum(1 for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,))
                      if "invalid" in t.user_attrs)
        study.sampler = sampler(spec, k, invalid)
        if k < len(spec.enqueue):
            study.enqueue_trial(spec.enqueue[k])
        trial = study.ask()
        params = {p.key: suggest(trial, p) for p in spec.params}
        start = time.monotonic()
        try:
            spec.world(params)
        except SweepError as err:
            trial.set_user_attr("invalid", str(err))
            study.tell(trial, state=TrialState.FAIL)
            refused += 1
            if log:
                log(f"candidate {k + 1}/{spec.candidates} (#{trial.number}) refused: {err}")
            if refused >= _MAX_INVALID:
                raise SweepError(f"{refused} candidates in a row were refused by the world; "
                                 f"narrow the params' ranges (last: {err})") from err
            continue
        refused = 0
        try:
            scored, _ = score(spec, params, spec.trials_per_point, spec.trial_seed, workers,
                              out, cluster)
        except BaseException:
            study.tell(trial, state=TrialState.FAIL)
            raise
        for key, value in (("summaries", scored.summaries), ("measures", scored.measures),
                           ("wall_s", round(time.monotonic() - start, 2))):
            trial.set_user_attr(key, value)
        for name, violation in zip(spec.constraints, scored.violations):
            trial.set_constraint(name, violation)  # <= 0: the trend holds
        study.tell(trial, scored.objectives)
        if log:
            log(calibration_report.candidate_line(
                spec, study.get_trials(deepcopy=False)[trial.number], k + 1))


def run_finalist(spec: Spec, trial: FrozenTrial, out: Path, workers: int,
                 cluster: str | None = None) -> Finalist:
    """Re-run a candidate at the finalists' trials and seed into ``out/finalists/`` (its
    trials.csv, summary.json and world.yaml; a finished or partial run is resumed)."""
    trials, seed = spec.finalists.trials_per_point, spec.finalists.trial_seed
    where = out / "finalists" / f"candidate-{trial.number}"
    world = spec.world(trial.params)
    points = spec.points(world)
    done = read_rows(where / "trials.csv", points) if (where / "trials.csv").exists() else []
    log = TrialLog(where / "trials.csv", points, done)
    bar = Progress(len(points) * trials, f"finalist #{trial.number}")
    if done:
        bar.add(len(done))
    try:
        scored, rows = score(spec, trial.params, trials, seed, workers, where, cluster,
                             bar.add, done, log.append)
    finally:
        log.close()
    meta = {"candidate": trial.number, "params": trial.params, "trials_per_point": trials,
            "seed": seed, "engine": "batch"}
    write_outputs(points, rows, where, meta)
    world_config.save(world, where / "world.yaml")
    return Finalist(trial.number, trial.params, scored)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="colcos-calibrate", description=__doc__.splitlines()[0])
    p.add_argument("spec", type=Path, help="calibration spec (YAML; see config/calibrate-*.yaml)")
    p.add_argument("--out", type=Path, required=True, help="study directory (study.db, "
                   "report.md, best/, finalists/, figures)")
    p.add_argument("--resume", action="store_true", help="continue the study in --out (the "
                   "same spec and settings; another process may be running it too)")
    p.add_argument("--workers", type=int, default=default_workers(),
                   help="worker processes for the batch engine (default: the CPU count)")
    p.add_argument("--cluster", help="a Dask scheduler tcp://HOST:PORT or local:W")
    p.add_argument("--trials-per-point", type=int, help="instead of the spec's")
    p.add_argument("--candidates", type=int, help="instead of the spec's (a resumed study "
                   "may be given more)")
    p.add_argument("--seed", type=int, help="sampler seed instead of the spec's")
    return p


def _settings(args: argparse.Namespace, spec: Spec) -> dict[str, Any]:
    return {"spec": str(args.spec.resolve()), "spec_text": args.spec.read_text("utf-8"),
            "seed": spec.seed, "trials_per_point": spec.trials_per_point}


def _prepare(args: argparse.Namespace) -> Spec:
    """The spec with the command line's overrides, checked against ``--out``'s study."""
    overrides = {k: v for k, v in (("seed", args.seed), ("candidates", args.candidates),
                                   ("trials_per_point", args.trials_per_point)) if v is not None}
    spec = calibration_spec.load(args.spec, overrides)
    path = args.out / SETTINGS
    settings = _settings(args, spec)
    if args.resume:
        try:
            saved = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as err:
            raise SweepError(f"--resume: cannot read {str(path)!r} ({err}); expected the "
                             "--out of a colcos-calibrate study") from err
        differ = [k for k in ("spec_text", "seed", "trials_per_point") if saved[k] != settings[k]]
        if differ:
            raise SweepError(f"--resume {str(args.out)!r}: {', '.join(differ)} differ from "
                             f"the study's ({path}); expected the spec and settings it was "
                             "started with")
    elif (args.out / STUDY_DB).exists():
        raise SweepError(f"--out {str(args.out)!r} holds a study already; give --resume to "
                         "continue it, or another --out")
    else:
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(settings, indent=2) + "\n", encoding="utf-8")
    return spec


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    try:
        spec = _prepare(args)
    except InterfaceError as err:
        print(f"colcos-calibrate: {err}", file=sys.stderr)
        return 2
    print(f"colcos-calibrate: {spec.name}, {spec.candidates} candidates x "
          f"{len(spec.points(spec.base))} points x {spec.trials_per_point} trials, "
          f"{args.workers} workers -> {args.out}", file=sys.stderr)
    with sigterm_as_ctrl_c():
        try:
            study = open_study(spec, args.out)
            run_study(spec, study, args.out, args.workers, args.cluster,
                      lambda line: print(line, file=sys.stderr, flush=True))
            finals = [run_finalist(spec, t, args.out, args.workers, args.cluster) for t in
                      calibration_report.ranked(complete(study))[:spec.finalists.count]]
        except InterfaceError as err:
            print(f"colcos-calibrate: {err}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f"\ncolcos-calibrate: interrupted; colcos-calibrate {args.spec} --out {args.out} "
                  "--resume continues the study", file=sys.stderr)
            return INTERRUPTED
    written = calibration_report.write(spec, study, finals, args.out)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
