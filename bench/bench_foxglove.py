"""Cost of watching a lockstep deployment in Foxglove: real-time factor with colcos-foxglove
and one connected client against none, in the same run.

    .venv/bin/python bench/bench_foxglove.py               # N = 12, 2 pairs
    .venv/bin/python bench/bench_foxglove.py --robots 6 --pairs 3

Each pair runs the same deployment (lockstep at full speed, 20 Hz control, 30 s of sim time)
through scripts/deploy.sh once plain and once with ``--foxglove``, a client subscribed to
what the shipped layout shows (the scene, transforms, the screen's JPEG, /arena/status,
robot_1's wheel commands and proximity) and reading everything. It prints both real-time
factors, their ratio (watched / plain; goal >= 0.9) and how many messages the client got.
Like bench_ros.py it runs itself in a loopback-only network namespace. Results:
bench/README.md.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from bench_ros import ROOT, _result, _world, rerun_isolated, ros_env

sys.path.insert(0, str(ROOT / "tests"))
from foxglove_client import FoxgloveClient  # noqa: E402  (the tests' client)

WATCHED = ("/colcos/scene", "/colcos/tf", "/colcos/pheromone_image/compressed",
           "/arena/status", "/robot_1/wheel_cmd", "/robot_1/proximity")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def watch(url: str, done: threading.Event, counts: dict[str, int]) -> None:
    """Subscribe to WATCHED as the channels appear and read until ``done``."""
    client = FoxgloveClient(url)
    try:
        while not done.is_set():
            for topic in WATCHED:
                if topic in client.channels and topic not in client.subscriptions.values():
                    client.subscribe(topic)
            client.poll(done.is_set, 0.2)
            for topic, got in client.messages.items():
                counts[topic] = counts.get(topic, 0) + len(got)
            client.messages.clear()
    finally:
        client.close()


def bridge_cpu_s(done: threading.Event, out: list[float]) -> None:
    """Until ``done``: the CPU seconds (user + system) colcos-foxglove has used, in out[0]."""
    tick = os.sysconf("SC_CLK_TCK")
    while not done.wait(0.25):
        for entry in Path("/proc").iterdir():
            try:
                if entry.name.isdigit() and b"colcos-foxglove" in (entry / "cmdline").read_bytes():
                    fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                    out[0] = (int(fields[11]) + int(fields[12])) / tick
            except OSError:
                continue


def run(env: dict[str, str], robots: int, watched: bool, tmp: Path, tag: str
        ) -> tuple[dict, dict[str, int], float]:
    import yaml

    world = tmp / f"world-{tag}.yaml"
    world.write_text(yaml.safe_dump(_world(robots, 20.0, 30.0)))
    out = tmp / f"run-{tag}"
    port = free_port()
    extra = ["--foxglove-port", str(port)] if watched else []
    deploy = subprocess.Popen([str(ROOT / "scripts" / "deploy.sh"), "--config", str(world),
                               "--out", str(out), "--no-plot", *extra], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    counts: dict[str, int] = {}
    done = threading.Event()
    cpu = [0.0]
    sampler = threading.Thread(target=bridge_cpu_s, args=(done, cpu))
    sampler.start()
    watcher = None
    assert deploy.stdout is not None
    for line in deploy.stdout:
        if watched and watcher is None and line.startswith("deploy: Foxglove on"):
            watcher = threading.Thread(target=watch, args=(f"ws://127.0.0.1:{port}", done,
                                                           counts))
            watcher.start()
    deploy.wait(timeout=600)
    done.set()
    sampler.join()
    if watcher is not None:
        watcher.join()
    return _result(out), counts, cpu[0]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", type=int, default=12)
    parser.add_argument("--pairs", type=int, default=2)
    args = parser.parse_args()
    code = rerun_isolated()
    if code is not None:
        return code
    env = ros_env("44")
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          f"loopback-only network namespace; N = {args.robots}, lockstep at full speed, "
          "20 Hz control, 30 s of sim time")
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            plain, _, _ = run(env, args.robots, False, Path(tmp), f"{k}-plain")
            watched, counts, cpu = run(env, args.robots, True, Path(tmp), f"{k}-watched")
            ratio = watched["real_time_factor"] / plain["real_time_factor"]
            ratios.append(ratio)
            print(f"   pair {k + 1}: real-time factor {plain['real_time_factor']:5.2f}x plain, "
                  f"{watched['real_time_factor']:5.2f}x watched (ratio {ratio:.2f}); the "
                  f"client got {sum(counts.values())} messages ({counts}); the bridge used "
                  f"{cpu:.1f} s of CPU in a trial of {watched['wall_time_s']:.1f} s")
    print(f"watched / plain real-time factor, median of {args.pairs}: "
          f"{statistics.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f}; "
          "goal >= 0.9)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
