"""The rig rehearsal against the simulated real-time deployment of the same world and seeds.

    .venv/bin/python bench/rehearsal_vs_sim.py --robots 4 --seeds 1 2 3 4 5 --out runs/cmp

For each seed, one after the other: ``scripts/rehearse.sh`` (every driver real, the world
emulated by colcos-twin) and ``scripts/deploy.sh --timing realtime`` (the simulated arena),
both on the paper's world. Prints a table per seed (outcome, T_f, tracker error, latencies,
CPU) and writes it to OUT/comparison.csv. Runs itself in a loopback-only network namespace
like bench_ros.py. Results: docs/rig.md ("Rehearsal against simulation").

    .venv/bin/python bench/rehearsal_vs_sim.py --analyse runs/cmp/comparison.csv \
        --population 400 --out runs/cmp-analysis

compares the rehearsals' finishing times of one or more comparison CSVs (the same world,
robots and T_out) with the batch engine's over seeds 1..K of that world, and the paired
simulations' with the same: a rank-sum test each (``stats.rank_sum``; a failure is a T_f
beyond T_out), printed, written to OUT/analysis.json and drawn as OUT/t_f_ecdf.png. With
``--per-seed M`` it also runs, for each rehearsed seed, M engine trials from that seed's
start poses with other robots' random streams, and ranks the rehearsal and the seed's
simulation among them (``stats.mid_rank``; uniform if each is drawn like them:
``stats.uniform_mean``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from bench_ros import BIN, ROOT, rerun_isolated, ros_env


def run(cmd: list[str], env: dict[str, str]) -> float:
    started = time.monotonic()
    subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   timeout=3600, check=False)
    return time.monotonic() - started


def engine_result(world: Path, robots: int, seed: int) -> dict[str, object]:
    """Outcome and T_f of the batch engine's trial of ``world`` with ``robots`` and ``seed``
    (what the real-time deployment gives: the robots answer within a step)."""
    from colcos_experiments import engine
    from colcos_interfaces_py import world as world_config

    config = world_config.load(world, {"robots.count": robots, "trial.seed": seed})
    sim = engine.run(config, [seed]).sim
    return {"success": bool(sim.success[0]),
            "finishing_time_s": round(sim.trial_time_s(0), 6) if sim.success[0] else None,
            "reason": sim.verdict(0).reason}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    parser.add_argument("--out", type=Path, default=Path("runs/rehearsal-vs-sim"))
    parser.add_argument("--sim", choices=("deploy", "engine"), default="deploy",
                        help="the simulated side: deploy.sh --timing realtime (default), or "
                        "the batch engine, which gives the same outcome and T_f (checked in "
                        "docs/rig.md) without the real time")
    parser.add_argument("--t-out", type=float, default=400.0,
                        help="T_out of both (default 400 s: the paper's 900 s would take "
                        "hours of real time for a few failures)")
    parser.add_argument("--analyse", type=Path, nargs="+", metavar="CSV",
                        help="no runs: compare the rehearsals of these comparison CSVs with "
                        "the engine's finishing times over --population seeds")
    parser.add_argument("--population", type=int, default=400, metavar="K",
                        help="--analyse: the engine's seeds 1..K (default 400)")
    parser.add_argument("--per-seed", type=int, default=0, metavar="M",
                        help="--analyse: also M engine trials from each rehearsed seed's start "
                        "poses with other random streams (default 0: none)")
    args = parser.parse_args()
    if args.analyse:
        return analyse(args.analyse, args.population, args.robots, args.t_out, args.out,
                       per_seed=args.per_seed)
    code = rerun_isolated()
    if code is not None:
        return code
    env = ros_env("45")
    args.out.mkdir(parents=True, exist_ok=True)
    world = args.out / "world.yaml"
    subprocess.run([str(BIN / "colcos-arena"), "--config", str(ROOT / "config" / "paper.yaml"),
                    "--set", f"trial.t_out_s={args.t_out}", "--check", "--save-config",
                    str(world)], env=env, stdout=subprocess.DEVNULL, check=True)
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          f"N = {args.robots}, the paper's world with T_out {args.t_out:g} s, seeds "
          f"{args.seeds}", flush=True)
    rows = []
    for seed in args.seeds:
        reh, sim = args.out / f"rehearsal-{seed}", args.out / f"sim-{seed}"
        reh_s = run([str(ROOT / "scripts" / "rehearse.sh"), "--config", str(world),
                     "--robots", str(args.robots),
                     "--seed", str(seed), "--out", str(reh), "--no-plot"], env)
        if args.sim == "engine":
            started = time.monotonic()
            s = engine_result(world, args.robots, seed)
            sim_s = time.monotonic() - started
        else:
            sim_s = run([str(ROOT / "scripts" / "deploy.sh"), "--config", str(world),
                         "--robots", str(args.robots),
                         "--seed", str(seed), "--out", str(sim), "--timing", "realtime",
                         "--no-plot"], env)
            s = json.loads((sim / "result.json").read_text()) \
                if (sim / "result.json").is_file() else {}
        if not (reh / "result.json").is_file() or not s:
            print(f"seed {seed}: no result.json (see {reh}/logs, {sim}/logs)", flush=True)
            continue
        r = json.loads((reh / "result.json").read_text())
        h = json.loads((reh / "rehearsal.json").read_text()) \
            if (reh / "rehearsal.json").is_file() else {}
        row = {
            "seed": seed,
            "rehearsal_success": r["success"], "rehearsal_t_f_s": r.get("finishing_time_s"),
            "sim_success": s["success"], "sim_t_f_s": s.get("finishing_time_s"),
            "rehearsal_reason": r.get("reason"), "sim_reason": s.get("reason"),
            "position_p99_mm": h.get("tracker_position_error_mm", {}).get("p99"),
            "heading_p99_deg": h.get("tracker_heading_error_deg", {}).get("p99"),
            "camera_to_pose_p50_ms": 1000 * (h.get("camera_to_pose_latency_s", {})
                                             .get("p50") or 0),
            "camera_to_pose_p99_ms": 1000 * (h.get("camera_to_pose_latency_s", {})
                                             .get("p99") or 0),
            "telemetry_to_command_p99_ms": 1000 * (h.get("telemetry_to_command_latency_s", {})
                                                   .get("p99") or 0),
            "lost_events": h.get("lost_events"),
            "frames_dropped": h.get("camera_frames", {}).get("dropped"),
            "tracked_fps": h.get("camera_frames", {}).get("tracked_per_s"),
            "camera_rate_hz": h.get("camera_frames", {}).get("rate_hz"),
            "render_p99_ms": 1000 * ((h.get("camera_render_s") or {}).get("p99") or 0),
            "late_commands": r.get("late_commands"),
            "cpu_cores_total": round(sum(v["cores"] for v in h.get("cpu", {}).values()), 2),
            "twin_cores": h.get("cpu", {}).get("twin", {}).get("cores"),
            "rehearsal_wall_s": round(reh_s, 1), "sim_wall_s": round(sim_s, 1),
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
        with open(args.out / "comparison.csv", "w", newline="") as f:
            out = csv.DictWriter(f, fieldnames=list(rows[0]))
            out.writeheader()
            out.writerows(rows)
    wins = sum(r["rehearsal_success"] for r in rows), sum(r["sim_success"] for r in rows)
    print(f"S_r: rehearsal {wins[0]}/{len(rows)}, simulation {wins[1]}/{len(rows)}")
    (args.out / "comparison.md").write_text(markdown(rows), encoding="utf-8")
    print(f"wrote {args.out / 'comparison.csv'}, {args.out / 'comparison.md'}")
    return 0


class AnalysisError(ValueError):
    """A comparison CSV or an option ``--analyse`` cannot use."""


COLUMNS = ("seed", "rehearsal_success", "rehearsal_t_f_s", "sim_success", "sim_t_f_s")


def t_f_or_inf(success: str, t_f: str, t_out: float, where: str) -> float:
    """A trial's finishing time from its CSV cells, ``math.inf`` for a failure (beyond
    T_out)."""
    if success not in ("True", "False"):
        raise AnalysisError(f"{where}: success {success!r}: expected True or False")
    if success == "False":
        return math.inf
    try:
        value = float(t_f)
    except ValueError:
        raise AnalysisError(f"{where}: T_f {t_f!r} of a success: expected seconds") from None
    if not 0.0 <= value <= t_out:
        raise AnalysisError(f"{where}: T_f {value:g} s: expected 0 to T_out {t_out:g} s "
                            "(another T_out? --t-out)")
    return value


def read_rows(csvs: list[Path], t_out: float) -> tuple[list[int], list[float], list[float]]:
    """(seeds, rehearsed T_f, simulated T_f) of the comparison CSVs."""
    seeds: list[int] = []
    rehearsed: list[float] = []
    paired: list[float] = []
    for path in csvs:
        with path.open(encoding="utf-8", newline="") as f:
            reader = csv.DictReader(f)
            lacking = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if lacking:
                raise AnalysisError(f"{path}: no column {', '.join(lacking)} "
                                    f"(expected {', '.join(COLUMNS)})")
            for line, row in enumerate(reader, start=2):
                where = f"{path}:{line}"
                if not row["seed"].isdigit():
                    raise AnalysisError(f"{where}: seed {row['seed']!r}: expected an integer "
                                        ">= 0")
                seeds.append(int(row["seed"]))
                rehearsed.append(t_f_or_inf(row["rehearsal_success"], row["rehearsal_t_f_s"],
                                            t_out, where))
                paired.append(t_f_or_inf(row["sim_success"], row["sim_t_f_s"], t_out, where))
    if not seeds:
        raise AnalysisError(f"no rows in {', '.join(map(str, csvs))}")
    if len(set(seeds)) != len(seeds):
        raise AnalysisError(f"a seed appears twice in {seeds}")
    return seeds, rehearsed, paired


STREAMS_FROM = 1_000_000  # --per-seed: the engine's trials take seeds from here on


def engine_t_f(config: Any, seeds: list[int]) -> list[float]:
    """The batch engine's T_f of ``config`` for each of ``seeds`` (inf: a failure)."""
    from colcos_experiments import engine

    sim = engine.run(config, seeds).sim
    return [sim.trial_time_s(i) if sim.success[i] else math.inf for i in range(len(seeds))]


def per_seed_ranks(config: Any, seeds: list[int], rehearsed: list[float],
                   paired: list[float], trials: int) -> dict[str, Any]:
    """For each seed: ``trials`` engine trials of ``config`` from the seed's start poses with
    the random streams of seeds STREAMS_FROM..; the rehearsal's and the simulation's
    mid-rank among them."""
    from colcos_arena import placement
    from colcos_experiments import stats
    from colcos_interfaces_py import world as world_config
    from colcos_interfaces_py.spec import DEFAULT_SPEC

    streams = list(range(STREAMS_FROM, STREAMS_FROM + trials))
    rows = []
    for seed, r, s in zip(seeds, rehearsed, paired):
        poses = placement.initial_poses(config, DEFAULT_SPEC, seed=seed)
        sample = engine_t_f(world_config.with_overrides(
            config, {"robots.poses": poses.tolist()}), streams)
        median = float(np.median(sample))
        rows.append({"seed": seed, "rehearsal_t_f_s": r if math.isfinite(r) else None,
                     "sim_t_f_s": s if math.isfinite(s) else None,
                     "median_t_f_s": median if math.isfinite(median) else None,
                     "successes": sum(map(math.isfinite, sample)),
                     "rehearsal_rank": stats.mid_rank(r, sample),
                     "sim_rank": stats.mid_rank(s, sample)})
        print(f"  seed {seed}: from its start poses, median T_f {median:.1f} s over {trials}; "
              f"rehearsal at rank {rows[-1]['rehearsal_rank']:.2f}, simulation at "
              f"{rows[-1]['sim_rank']:.2f}", flush=True)
    return {"trials_per_seed": trials, "seeds": rows,
            "rehearsal_ranks": asdict(stats.uniform_mean([r["rehearsal_rank"] for r in rows])),
            "sim_ranks": asdict(stats.uniform_mean([r["sim_rank"] for r in rows]))}


def analyse(csvs: list[Path], population: int, robots: int, t_out: float, out: Path,
            per_seed: int = 0) -> int:
    """The rehearsals' T_f against the engine's distribution (module docstring)."""
    from colcos_experiments import stats
    from colcos_interfaces_py import world as world_config

    try:
        if population < 1:
            raise AnalysisError(f"--population {population}: expected an integer >= 1")
        if per_seed < 0:
            raise AnalysisError(f"--per-seed {per_seed}: expected an integer >= 0")
        seeds, rehearsed, paired = read_rows(csvs, t_out)
    except (AnalysisError, OSError) as err:
        print(f"rehearsal_vs_sim: {err}", file=sys.stderr)
        return 2
    config = world_config.load(ROOT / "config" / "paper.yaml",
                               {"robots.count": robots, "trial.t_out_s": t_out})
    started = time.monotonic()
    print(f"the engine: {population} trials of the paper's world, N = {robots}, "
          f"T_out {t_out:g} s ...", flush=True)
    population_t_f = engine_t_f(config, list(range(1, population + 1)))
    print(f"  {time.monotonic() - started:.0f} s", flush=True)

    def side(values: list[float]) -> dict[str, Any]:
        """Count, successes and median T_f (null when beyond T_out: half failed or more)."""
        median = float(np.median(values))
        return {"n": len(values), "successes": sum(map(math.isfinite, values)),
                "median_t_f_s": median if math.isfinite(median) else None}

    report = {
        "robots": robots, "t_out_s": t_out, "seeds": seeds, "population_seeds": population,
        "rehearsal": side(rehearsed), "paired_simulation": side(paired),
        "engine": side(population_t_f),
        "rehearsal_vs_engine": asdict(stats.rank_sum(rehearsed, population_t_f)),
        "paired_simulation_vs_engine": asdict(stats.rank_sum(paired, population_t_f)),
        "rehearsal_vs_paired_simulation": asdict(stats.rank_sum(rehearsed, paired)),
        "rehearsal_sooner_than_its_simulation": sum(r < s for r, s in zip(rehearsed, paired)),
    }
    if per_seed:
        print(f"the engine from each seed's start poses, {per_seed} trials each ...", flush=True)
        report["per_seed"] = per_seed_ranks(config, seeds, rehearsed, paired, per_seed)
    out.mkdir(parents=True, exist_ok=True)
    (out / "analysis.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    for key in ("rehearsal", "paired_simulation", "engine"):
        r = report[key]
        median = "beyond T_out" if r["median_t_f_s"] is None else f"{r['median_t_f_s']:.1f} s"
        print(f"{key}: {r['successes']}/{r['n']} succeeded, median T_f {median} "
              "(a failure counted beyond T_out)")
    for key in ("rehearsal_vs_engine", "paired_simulation_vs_engine",
                "rehearsal_vs_paired_simulation"):
        t = report[key]
        print(f"{key}: P(first sooner) {t['a_below']:.2f}, z {t['z']:.2f}, p {t['p']:.3f}")
    print(f"a rehearsal sooner than its own seed's simulation: "
          f"{report['rehearsal_sooner_than_its_simulation']} of {len(seeds)}")
    if per_seed:
        for key in ("rehearsal_ranks", "sim_ranks"):
            u = report["per_seed"][key]
            print(f"{key} among their seeds' engine trials: mean {u['mean']:.2f} (0.5: drawn "
                  f"alike), z {u['z']:.2f}, p {u['p']:.3f}")
    ecdf_figure(out / "t_f_ecdf.png", {"rehearsal": rehearsed, "its seeds simulated": paired,
                                       f"engine, seeds 1-{population}": population_t_f},
                t_out)
    print(f"wrote {out / 'analysis.json'}, {out / 't_f_ecdf.png'}")
    return 0


def ecdf_figure(path: Path, sets: dict[str, list[float]], t_out: float) -> None:
    """The fraction of trials finished by each time, one line a set (failures never)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, values in sets.items():
        finite = np.sort([v for v in values if math.isfinite(v)])
        ax.step(np.concatenate([[0.0], finite, [t_out]]),
                np.concatenate([[0.0], np.arange(1, finite.size + 1), [finite.size]])
                / len(values), where="post", label=f"{label} (n = {len(values)})")
    ax.set_xlim(0.0, t_out)
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel("finishing time T_f (s)")
    ax.set_ylabel("fraction of trials finished")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _num(value: Any, digits: int) -> str:
    return "—" if value is None or value == "" else f"{float(value):.{digits}f}"


def markdown(rows: list[dict[str, Any]]) -> str:
    """The comparison as the Markdown table of docs/rig.md."""
    head = ("| seed | rehearsal | T_f (s) | simulation | T_f (s) | position p99 (mm) | "
            "heading p99 (°) | camera → pose p50 / p99 (ms) | telemetry → command p99 (ms) "
            "| lost | frames dropped | tracked fps (camera) | CPU (cores, all) | twin (cores) "
            "| late commands |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    outcome = {True: "success", False: "failure"}
    for r in rows:
        lines.append(
            f"| {r['seed']} | {outcome[bool(r['rehearsal_success'])]} | "
            f"{_num(r['rehearsal_t_f_s'], 1)} | {outcome[bool(r['sim_success'])]} | "
            f"{_num(r['sim_t_f_s'], 1)} | {_num(r['position_p99_mm'], 2)} | "
            f"{_num(r['heading_p99_deg'], 2)} | {_num(r['camera_to_pose_p50_ms'], 0)} / "
            f"{_num(r['camera_to_pose_p99_ms'], 0)} | "
            f"{_num(r['telemetry_to_command_p99_ms'], 0)} | {r['lost_events']} | "
            f"{r['frames_dropped']} | {_num(r['tracked_fps'], 1)} "
            f"({_num(r['camera_rate_hz'], 0)}) | {_num(r['cpu_cores_total'], 2)} | "
            f"{_num(r['twin_cores'], 2)} | {r['late_commands']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
