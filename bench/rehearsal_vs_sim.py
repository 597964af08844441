"""The rig rehearsal against the simulated real-time deployment of the same world and seeds.

    .venv/bin/python bench/rehearsal_vs_sim.py --robots 4 --seeds 1 2 3 4 5 --out runs/cmp

For each seed, one after the other: ``scripts/rehearse.sh`` (every driver real, the world
emulated by colcos-twin) and ``scripts/deploy.sh --timing realtime`` (the simulated arena),
both on the paper's world. Prints a table per seed (outcome, T_f, tracker error, latencies,
CPU) and writes it to OUT/comparison.csv. Runs itself in a loopback-only network namespace
like bench_ros.py. Results: docs/rig.md ("Rehearsal against simulation").
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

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
    args = parser.parse_args()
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
