"""PNG figures of a sweep in the style of the paper's Fig. 9 and Fig. 10."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from colcos_experiments.stats import PointSummary
from colcos_experiments.sweep import TrialRow


def _points(summaries: Sequence[PointSummary], experiment: str) -> list[PointSummary]:
    return [p for p in summaries if p["experiment"] == experiment]


def _wilson_bars(points: list[PointSummary]) -> list[list[float]]:
    """Error bar lengths (below, above) of each point's S_r to its Wilson interval."""
    return [[max(0.0, p["success_rate"] - p["wilson_95"][0]) for p in points],
            [max(0.0, p["wilson_95"][1] - p["success_rate"]) for p in points]]


def _sr_tf(ax_sr: Axes, ax_tf: Axes, xs: list[float], points: list[PointSummary],
           rows: Sequence[TrialRow], key: str, xlabel: str) -> None:
    sr = [p["success_rate"] for p in points]
    ax_sr.errorbar(xs, sr, yerr=_wilson_bars(points), fmt="o-", color="tab:red", capsize=3,
                   label="S_r (95 % Wilson)")
    ax_sr.set_ylim(-0.02, 1.02)
    ax_sr.set_ylabel("success rate S_r", color="tab:red")
    ax_sr.set_xlabel(xlabel)
    for x, p in zip(xs, points):
        times = [t for r in rows if r.experiment == p["experiment"]
                 and r.params.get(key) == p["params"][key] and (t := r.finishing_time_s)
                 is not None and r.success]
        ax_tf.plot([x] * len(times), times, ".", color="tab:blue", alpha=0.35, ms=4)
    means = [p["t_f"]["mean"] for p in points]
    ax_tf.plot([x for x, m in zip(xs, means) if m is not None],
               [m for m in means if m is not None], "s--", color="navy", label="mean T_f")
    ax_tf.set_ylabel("finishing time T_f (s), successful trials", color="tab:blue")


def _label(value: object) -> str:
    """A grid value as a tick label (null: "none")."""
    if value is None:
        return "none"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def draw(summaries: Sequence[PointSummary], rows: Sequence[TrialRow], out: Path
         ) -> list[Path]:
    """Write one PNG per experiment among the points' ``summaries``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    ablation = _points(summaries, "ablation")
    if ablation:
        fig, ax = plt.subplots(figsize=(4.5, 3.5))
        labels = ["both pheromones" if p["params"]["repellent"] else "attractive only"
                  for p in ablation]
        sr = [p["success_rate"] for p in ablation]
        ax.bar(labels, sr, yerr=_wilson_bars(ablation), capsize=4, color=["tab:purple", "tab:blue"])
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("success rate S_r")
        ax.set_title(f"Ablation, N = 6, {ablation[0]['trials']} trials each")
        for i, v in enumerate(sr):
            ax.text(i, v + 0.03, f"{v:.2f}", ha="center")
        written.append(save(fig, out / "ablation.png"))
    for name, key, xlabel, scale in (("swarm-size", "robots", "number of robots N", 1.0),
                                     ("diffusion", "sigma_a_m", "sigma_A (cm)", 100.0)):
        points = _points(summaries, name)
        if not points:
            continue
        fig, ax_sr = plt.subplots(figsize=(5.5, 3.8))
        ax_tf = ax_sr.twinx()
        xs = [p["params"][key] * scale for p in points]
        _sr_tf(ax_sr, ax_tf, xs, points, rows, key, xlabel)
        ax_sr.set_title(f"{name}: {points[0]['trials']} trials per point")
        written.append(save(fig, out / f"{name}.png"))
    for name in dict.fromkeys(p["experiment"] for p in summaries):
        points = _points(summaries, name)
        keys = list(points[0]["params"])
        if name in ("ablation", "swarm-size", "diffusion") or len(keys) != 1:
            continue  # a custom grid of one key: S_r and T_f against its values, in order
        key = keys[0]
        fig, ax_sr = plt.subplots(figsize=(5.5, 3.8))
        ax_tf = ax_sr.twinx()
        xs = list(range(len(points)))
        _sr_tf(ax_sr, ax_tf, xs, points, rows, key, key)
        ax_sr.set_xticks(xs, [_label(p["params"][key]) for p in points])
        ax_sr.set_title(f"{name}: {points[0]['trials']} trials per point")
        written.append(save(fig, out / f"{name}.png"))
    return written


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG (tight layout, 120 dpi) and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
