"""Cost of recording a lockstep deployment: real-time factor with and without --record.

    .venv/bin/python bench/bench_record.py                 # N = 6 and 12, 2 pairs each
    .venv/bin/python bench/bench_record.py --sizes 12 --pairs 3

Each pair runs the same deployment (20 Hz control, 30 s of sim time) through
scripts/deploy.sh once without and once with ``--record``, one after the other, and prints
both real-time factors and their ratio (recorded / plain): with ``--record`` the recorder is
a member of the lockstep barrier, so a step waits until the bag holds every message of it.
It also prints how much longer the whole deployment took (launch to exit, minus the trial's
wall time: start-up and shutdown) and checks that the bag holds one message per topic and
step. Like bench_ros.py it runs itself in a loopback-only network namespace with its own
/dev/shm. Results: bench/README.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_ros import ROOT, _result, _world, rerun_isolated, ros_env


def run(env: dict[str, str], robots: int, record: bool, tmp: Path,
        tag: str) -> tuple[dict, float]:
    """One deployment; (result.json, wall seconds from launch to exit)."""
    import yaml

    world = tmp / f"world-{tag}.yaml"
    world.write_text(yaml.safe_dump(_world(robots, 20.0, 30.0)))
    out = tmp / f"run-{tag}"
    started = time.monotonic()
    subprocess.run([str(ROOT / "scripts" / "deploy.sh"), "--config", str(world), "--out",
                    str(out), "--no-plot", *(["--record"] if record else [])], env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=600,
                   check=False)
    took = time.monotonic() - started
    result = _result(out)
    if record:
        check_complete(out, result)
    return result, took


def check_complete(out: Path, result: dict) -> None:
    """The bag holds one /clock, reading, pose and command per step (RuntimeError if not)."""
    from colcos_bag.reader import bag_info

    steps = round(result["sim_time_s"] / result["control_period_s"]) + 1
    counts = {t.name: t.message_count for t in bag_info(out / "bag").topics}
    resent = result.get("resent_readings", 0)
    per_step = ["/clock"] + [f"/{r['name']}/{kind}" for r in result["robots"]
                             for kind in ("tracked_pose", "wheel_cmd")]
    readings = sum(counts.get(f"/{r['name']}/{kind}", 0) for r in result["robots"]
                   for kind in ("colour_sensors", "proximity"))
    wrong = {t: counts.get(t, 0) for t in per_step if counts.get(t, 0) != steps}
    if wrong or readings != 2 * steps * len(result["robots"]) + 2 * resent:
        raise RuntimeError(f"bag of {out} is not complete: {steps} steps, {wrong}, "
                           f"{readings} readings ({resent} resent)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[6, 12])
    parser.add_argument("--pairs", type=int, default=2,
                        help="deployments with and without --record per size")
    args = parser.parse_args()
    code = rerun_isolated()
    if code is not None:
        return code
    env = ros_env("43")
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          "loopback-only network namespace; lockstep, 20 Hz control, 30 s of sim time")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            ratios, extra = [], []
            for k in range(args.pairs):
                plain, plain_s = run(env, n, False, Path(tmp), f"{n}-{k}-plain")
                recorded, recorded_s = run(env, n, True, Path(tmp), f"{n}-{k}-record")
                ratio = recorded["real_time_factor"] / plain["real_time_factor"]
                more = ((recorded_s - recorded["wall_time_s"])
                        - (plain_s - plain["wall_time_s"]))
                ratios.append(ratio)
                extra.append(more)
                print(f"   N = {n:2d}, pair {k + 1}: real-time factor "
                      f"{plain['real_time_factor']:5.2f}x plain, "
                      f"{recorded['real_time_factor']:5.2f}x recorded (ratio {ratio:.2f}); "
                      f"start-up and shutdown {more:+.1f} s with --record")
            print(f"N = {n:2d}: recorded / plain real-time factor, median of {args.pairs}: "
                  f"{statistics.median(ratios):.2f} (range {min(ratios):.2f}-"
                  f"{max(ratios):.2f}); start-up and shutdown {statistics.median(extra):+.1f} "
                  "s; every bag complete")
    return 0


if __name__ == "__main__":
    sys.exit(main())
