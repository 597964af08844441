"""``colcos-twin report RUN_DIR``: a rehearsal's numbers in ``rehearsal.json`` and on the
terminal, and a figure of the tracked against the true paths.

It reads what the processes left: the twin's measurements (``twin.json``) and true paths
(``truth.csv``), the arena's ``result.json`` (outcome, lost robots) and ``trajectory.csv``
(the tracked poses the referee used), ``logs/cpu.txt`` (CPU per process, written by
scripts/rehearse.sh) and the serial bridge's log.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from colcos_arena import result as result_file
from colcos_arena import trajectory as trajectory_file
from colcos_twin.camera import CAMERA_STALL_S
from colcos_twin.measure import TRUTH_FILE

REHEARSAL_FILE = "rehearsal.json"
FIGURE = "rehearsal-paths.png"


def read_cpu(path: Path) -> dict[str, dict[str, float]]:
    """``logs/cpu.txt`` (``name cpu_s wall_s`` a line) as {name: {cpu_s, wall_s, cores}}."""
    out: dict[str, dict[str, float]] = {}
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        parts = line.split()
        if len(parts) != 3:
            continue
        cpu, wall = float(parts[1]), float(parts[2])
        out[parts[0]] = {"cpu_s": cpu, "wall_s": wall,
                         "cores": round(cpu / wall, 3) if wall > 0 else 0.0}
    return dict(sorted(out.items()))


def read_truth(path: Path) -> dict[str, np.ndarray]:
    """Per robot, ``[T, 3]`` rows (time, x, y) of ``truth.csv``."""
    rows: dict[str, list[tuple[float, float, float]]] = {}
    with open(path, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            rows.setdefault(row["robot"], []).append(
                (float(row["time_s"]), float(row["x_m"]), float(row["y_m"])))
    return {robot: np.array(r) for robot, r in rows.items()}


def compose(run: Path) -> dict[str, Any]:
    """The rehearsal's record (raises FileNotFoundError naming a missing file)."""
    twin_path = run / "twin.json"
    result_path = run / "result.json"
    for path in (twin_path, result_path):
        if not path.is_file():
            raise FileNotFoundError(f"{path}: missing (was the rehearsal run to the end?)")
    twin = json.loads(twin_path.read_text(encoding="utf-8"))
    result = result_file.load(result_path)  # ResultError, a ValueError, names the field
    tracking = result.tracking
    radio = twin.get("radio", {})
    return {
        "success": result.success, "reason": result.reason,
        "finishing_time_s": result.finishing_time_s,
        "robots": len(result.robots), "seed": result.seed,
        "tracker_position_error_mm": twin["tracker_position_error_mm"],
        "tracker_heading_error_deg": twin["tracker_heading_error_deg"],
        "lost_events": sum(r.times_lost for r in tracking.robots) if tracking else 0,
        "lost_at_end": list(tracking.lost) if tracking else [],
        "unresponsive": [r.name for r in result.robots if not r.responsive],
        "camera_frames": {**twin["camera_frames"],
                          "rate_hz": twin.get("camera_rate_hz"),
                          "skipped_while_rendering": twin.get("camera_frames_skipped", 0),
                          "stalls": twin.get("camera_stalls", 0)},
        "camera_render_s": twin.get("camera_render_s"),
        "camera_to_pose_latency_s": twin["camera_to_pose_latency_s"],
        "telemetry_to_command_latency_s": twin["telemetry_to_command_latency_s"],
        "radio_frames": {
            "to_robot": {"good": radio.get("to_robot frames", 0),
                         "lost": radio.get("to_robot lost", 0),
                         "corrupted": radio.get("to_robot corrupted", 0),
                         "bad": sum(v for k, v in radio.items() if k.startswith("to_robot ")
                                    and k.split(" ", 1)[1] in (
                                        "bad_trailer", "short_frame", "undecodable",
                                        "unknown_id", "bad_args"))},
            "to_pc": {"sent": radio.get("to_pc sent", 0), "lost": radio.get("to_pc lost", 0),
                      "corrupted": radio.get("to_pc corrupted", 0)}},
        "cpu": read_cpu(run / "logs" / "cpu.txt"),
    }


def _p(stats: dict[str, Any], scale: float = 1.0, unit: str = "") -> str:
    if not stats.get("n"):
        return "none"
    return (f"p50 {stats['p50'] * scale:.2f}{unit}, p99 {stats['p99'] * scale:.2f}{unit} "
            f"({stats['n']})")


def _rate(hz: float | None) -> str:
    return "-" if hz is None else f"{hz:.1f} fps"


def lines(record: dict[str, Any]) -> list[str]:
    """The terminal summary."""
    frames = record["camera_frames"]
    radio = record["radio_frames"]
    out = [
        f"rehearsal: {'SUCCESS' if record['success'] else 'FAILURE'} ({record['reason']})",
        f"  tracker error: position {_p(record['tracker_position_error_mm'], unit=' mm')}; "
        f"heading {_p(record['tracker_heading_error_deg'], unit=' deg')}",
        f"  lost events {record['lost_events']}; unresponsive: "
        f"{', '.join(record['unresponsive']) or 'none'}",
        f"  camera frames: {frames['rendered_while_tracking']} while tracking, "
        f"{frames['tracked']} tracked, {frames['dropped']} dropped; the tracker sustained "
        f"{_rate(frames.get('tracked_per_s'))} of {_rate(frames.get('rate_hz'))} "
        f"({frames.get('skipped_while_rendering', 0)} skipped while the twin rendered; "
        f"{frames.get('stalls', 0)} stalls over {CAMERA_STALL_S:g} s)",
        f"  latency camera -> pose {_p(record['camera_to_pose_latency_s'], 1000, ' ms')}; "
        f"telemetry -> wheel command {_p(record['telemetry_to_command_latency_s'], 1000, ' ms')}",
        f"  radio: to the robots {radio['to_robot']['good']} good, {radio['to_robot']['bad']} "
        f"bad, {radio['to_robot']['lost']} lost; to the PC {radio['to_pc']['sent']} sent, "
        f"{radio['to_pc']['lost']} lost",
        "  CPU (cores): " + ", ".join(f"{name} {v['cores']:.2f}"
                                      for name, v in record["cpu"].items()),
    ]
    return out


def figure(run: Path, path: Path) -> None:
    """The tracked paths (trajectory.csv) over the true ones (truth.csv)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tracked = trajectory_file.read(run)
    truth = read_truth(run / TRUTH_FILE)
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for i, robot in enumerate(tracked.robots):
        colour = f"C{i % 10}"
        if robot in truth:
            ax.plot(truth[robot][:, 1], truth[robot][:, 2], color=colour, lw=3, alpha=0.3,
                    label=f"{robot} true")
        ax.plot(tracked.poses[:, i, 0], tracked.poses[:, i, 1], color=colour, lw=1,
                label=f"{robot} tracked")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("rehearsal: tracked (thin) against true (wide) paths")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report_main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="colcos-twin report", description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="the rehearsal's run directory")
    p.add_argument("--no-plot", action="store_true", help="no figure")
    args = p.parse_args(argv)
    try:
        record = compose(args.run)
    except (OSError, ValueError, KeyError) as err:
        print(f"colcos-twin report: {err}", file=sys.stderr)
        return 2
    (args.run / REHEARSAL_FILE).write_text(json.dumps(record, indent=2) + "\n",
                                           encoding="utf-8")
    print("\n".join(lines(record)))
    if not args.no_plot and (args.run / TRUTH_FILE).is_file():
        try:
            figure(args.run, args.run / FIGURE)
        except (OSError, ValueError) as err:
            print(f"colcos-twin report: no figure: {err}", file=sys.stderr)
    return 0
