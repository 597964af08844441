"""What a calibration study writes: the ranking, best worlds, candidates.csv, the Pareto
front and parameter importances (PNG), and report.md."""

from __future__ import annotations

import csv
import json
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from optuna.trial import FrozenTrial, TrialState  # noqa: E402

from colcos_experiments.calibration_score import (  # noqa: E402
    TRENDS,
    Finalist,
    find_point,
    measures,
)
from colcos_experiments.stats import PointSummary  # noqa: E402
from colcos_interfaces_py import world as world_config  # noqa: E402

if TYPE_CHECKING:
    from colcos_experiments.calibration_spec import Spec

BEST = 3  # best worlds written at least (more when more finalists are asked for)


def violation(trial: FrozenTrial) -> float:
    """Total violation of the trend constraints (0: every trend holds)."""
    return float(sum(max(0.0, v) for v in trial.constraints.values()))


def _dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def pareto(points: Sequence[tuple[FrozenTrial, Sequence[float]]]) -> list[FrozenTrial]:
    """The trials whose vectors no other trial's vector dominates (all minimised)."""
    return [t for t, v in points if not any(_dominates(w, v) for _, w in points)]


def ranked(trials: Sequence[FrozenTrial]) -> list[FrozenTrial]:
    """Feasible trials first (the Pareto front, then the rest, each by objective values),
    then infeasible ones by their violation."""
    feasible = [t for t in trials if violation(t) == 0.0]
    front = {t.number for t in pareto([(t, t.values) for t in feasible])}
    return sorted(trials, key=lambda t: (violation(t) > 0.0, violation(t),
                                         t.number not in front, list(t.values), t.number))


def _number(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def _params(params: dict[str, Any]) -> str:
    return ", ".join(f"{k.removeprefix('controller.')}={_number(v)}" for k, v in params.items())


def _constraints(spec: Spec, trial: FrozenTrial) -> list[float]:
    """The trial's constraint values in the spec's order."""
    return [trial.constraints[key] for key in spec.constraints]


def _violated(spec: Spec, constraints: Sequence[float]) -> list[str]:
    return [key for key, v in zip(spec.constraints, constraints) if v > 0.0]


def candidate_line(spec: Spec, trial: FrozenTrial, index: int) -> str:
    """One candidate's progress line."""
    broken = _violated(spec, _constraints(spec, trial))
    values = ", ".join(f"{o.label.split(',')[0]} {_number(v, 4)}"
                       for o, v in zip(spec.objectives, trial.values))
    return (f"candidate {index}/{spec.candidates} (#{trial.number}): {_params(trial.params)} "
            f"-> {values}; " + ("every trend holds" if not broken else
                                "violates " + ", ".join(broken))
            + f"; {trial.user_attrs['wall_s']:.1f} s")


def _plot_pareto(spec: Spec, trials: Sequence[FrozenTrial], path: Path) -> None:
    """Candidates in objective space (one objective: against the total trend violation)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    two = len(spec.objectives) > 1
    xy = {t.number: (t.values[0], t.values[1] if two else violation(t)) for t in trials}
    ok = [t for t in trials if violation(t) == 0.0]
    bad = [t for t in trials if violation(t) > 0.0]
    styles: tuple[tuple[list[FrozenTrial], dict[str, Any], str], ...] = (
        (bad, {"facecolors": "none", "edgecolors": "grey"}, "infeasible (a trend broken)"),
        (ok, {"color": "tab:blue"}, "feasible (every trend holds)"))
    for group, style, label in styles:
        if group:
            ax.scatter([xy[t.number][0] for t in group], [xy[t.number][1] for t in group],
                       label=label, **style)
    front = sorted(pareto([(t, xy[t.number]) for t in (ok if two else trials)]),
                   key=lambda t: xy[t.number])
    if front:
        ax.plot([xy[t.number][0] for t in front], [xy[t.number][1] for t in front], "-o",
                color="tab:red", mfc="none", label="Pareto front")
        for t in front:
            ax.annotate(f"#{t.number}", xy[t.number], textcoords="offset points",
                        xytext=(4, 4), fontsize=8)
    ax.set_xlabel(spec.objectives[0].label)
    ax.set_ylabel(spec.objectives[1].label if two else "total trend violation")
    ax.set_title(f"{spec.name}: {len(trials)} candidates")
    if not trials:
        ax.text(0.5, 0.5, "no finished candidate", ha="center", transform=ax.transAxes)
    else:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _objective(i: int) -> Callable[[FrozenTrial], float]:
    return lambda trial: float(trial.values[i])


def importances(spec: Spec, study: optuna.Study) -> tuple[dict[str, dict[str, float]], str]:
    """PED-ANOVA importances of the open parameters for each objective and for the trend
    violation (``{target: {param: importance}}``), or an empty mapping and the reason."""
    trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if len(trials) < 2:
        return {}, f"needs at least 2 finished candidates (has {len(trials)})"
    quantile = min(0.5, max(0.1, 5 / len(trials)))  # at least 5 trials in the top quantile
    evaluator = optuna.importance.PedAnovaImportanceEvaluator(target_quantile=quantile)
    targets: list[tuple[str, Callable[[FrozenTrial], float]]] = [
        (o.label, _objective(i)) for i, o in enumerate(spec.objectives)]
    if spec.constraints:
        targets.append(("total trend violation", violation))
    out: dict[str, dict[str, float]] = {}
    reasons = []
    for label, target in targets:
        try:
            with warnings.catch_warnings():  # its notes on small studies; the figure says
                warnings.simplefilter("ignore", UserWarning)
                out[label] = optuna.importance.get_param_importances(
                    study, evaluator=evaluator, target=target)
        except (ValueError, RuntimeError, ZeroDivisionError) as err:
            reasons.append(f"{label}: {err}")
    return out, "; ".join(reasons)


def _plot_importances(spec: Spec, found: dict[str, dict[str, float]], reason: str,
                      path: Path) -> None:
    keys = [p.key for p in spec.params]
    fig, ax = plt.subplots(figsize=(7.0, 0.5 * len(keys) + 1.8))
    height = 0.8 / max(1, len(found))
    for j, (label, values) in enumerate(found.items()):
        ax.barh([i + j * height for i in range(len(keys))],
                [values.get(k, 0.0) for k in keys], height=height, label=label)
    ax.set_yticks([i + 0.4 - height / 2 for i in range(len(keys))], keys, fontsize=8)
    ax.set_xlabel("importance (PED-ANOVA, normalised)")
    ax.set_title(f"{spec.name}: parameter importances")
    if found:
        ax.legend(fontsize=7)
    if reason:
        ax.text(0.5, 0.02, reason[:120], ha="center", fontsize=7, transform=ax.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _write_candidates(spec: Spec, study: optuna.Study, path: Path) -> None:
    keys = [p.key for p in spec.params]
    trends = [t.measure for t in TRENDS.values()]
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["number", "state", *keys, *(o.label for o in spec.objectives), *trends,
                    "violation", "wall_s"])
        for t in study.get_trials(deepcopy=False):
            done = t.state is TrialState.COMPLETE
            w.writerow([t.number, t.state.name, *(t.params.get(k, "") for k in keys),
                        *(t.values if done else [""] * len(spec.objectives)),
                        *(_cell(t.user_attrs["measures"].get(m)) if done else ""
                          for m in trends),
                        violation(t) if done else "", t.user_attrs.get("wall_s", "")])


def _cell(value: float | None) -> str:
    return "" if value is None else repr(value)


def _table(spec: Spec, rows: Sequence[tuple[str, dict[str, Any], Sequence[float],
                                             Sequence[float], Sequence[PointSummary]]]
           ) -> list[str]:
    """Markdown: one row per candidate with its objectives, trend measures and S_r / T_f."""
    header = ["candidate", "parameters", *(o.label for o in spec.objectives),
              *(f"{k} ({_number(v)})" for k, v in spec.constraints.items()), "broken"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, params, objectives, constraints, summaries in rows:
        found = measures(summaries)
        cells = [name, _params(params), *(_number(v, 4) for v in objectives),
                 *(_number(found[TRENDS[k].measure]) for k in spec.constraints),
                 ", ".join(_violated(spec, constraints)) or "none"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _points(summaries: Sequence[PointSummary]) -> str:
    return "; ".join(f"{s['experiment']} {_params(s['params'])}: S_r {s['success_rate']:.2f}, "
                     f"T_f median {_number(s['t_f']['median'], 4)}" for s in summaries)


def write(spec: Spec, study: optuna.Study, finals: Sequence[Finalist], out: Path
          ) -> list[Path]:
    """Write every output of the study into ``out``; the paths written."""
    trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    order = ranked(trials)
    written = []
    for rank, t in enumerate(order[:max(BEST, spec.finalists.count)], start=1):
        written.append(world_config.save(spec.world(t.params),
                                         out / "best" / f"rank-{rank}-candidate-{t.number}.yaml"))
    _write_candidates(spec, study, out / "candidates.csv")
    _plot_pareto(spec, trials, out / "pareto.png")
    found, reason = importances(spec, study)
    _plot_importances(spec, found, reason, out / "importances.png")
    written += [out / "candidates.csv", out / "pareto.png", out / "importances.png"]
    feasible = sum(1 for t in trials if violation(t) == 0.0)
    failed = sum(1 for t in study.get_trials(deepcopy=False) if t.state is TrialState.FAIL)
    lines = [f"# Calibration study {spec.name}", "",
             f"Written {time.strftime('%Y-%m-%d %H:%M')}; sampler {spec.sampler} seed "
             f"{spec.seed}, trial seed {spec.trial_seed}, {spec.trials_per_point} trials a "
             f"point on {len(spec.points(spec.base))} points; {len(trials)} candidates "
             f"finished ({feasible} with every trend), {failed} refused or interrupted.", "",
             "Constraints (" + ", ".join(f"{k} {_number(v)}: {TRENDS[k].meaning}"
                                         for k, v in spec.constraints.items()) + ").", "",
             "## Best candidates (the study's trials)", ""]
    lines += _table(spec, [(f"#{t.number}", t.params, t.values, _constraints(spec, t),
                            t.user_attrs["summaries"]) for t in order[:10]])
    if finals:
        lines += ["", f"## Finalists ({spec.finalists.trials_per_point} trials a point, "
                  f"trial seed {spec.finalists.trial_seed})", ""]
        lines += _table(spec, [(f"#{f.candidate}", f.params, f.scored.objectives,
                                f.scored.violations, f.scored.summaries) for f in finals])
        lines += [""] + [f"- #{f.candidate}: {_points(f.scored.summaries)}" for f in finals]
    best = order[0] if order else None
    if best is not None:
        n6 = find_point(best.user_attrs["summaries"], "swarm-size", {"robots": 6})
        lines += ["", f"Best candidate #{best.number}: " + json.dumps(best.params)
                  + ("" if n6 is None else f"; N = 6: S_r {n6['success_rate']:.2f}")]
    lines += ["", "Figures: `pareto.png`, `importances.png`"
              + (f" (importances: {reason})" if reason else "") + "; every candidate: "
              "`candidates.csv`; worlds: `best/`" + (", `finalists/`" if finals else "") + "."]
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    written.append(out / "report.md")
    return written


__all__ = ["candidate_line", "importances", "pareto", "ranked", "violation", "write"]
