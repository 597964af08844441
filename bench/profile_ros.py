"""Where a lockstep deployment's time goes: py-spy samples of the arena and one robot.

    .venv/bin/pip install 'colcos[bench]'            # py-spy (once)
    .venv/bin/python bench/profile_ros.py            # N = 6, 20 Hz, 8 s of samples
    .venv/bin/python bench/profile_ros.py --robots 12 --seconds 15 --out /tmp/profile

Runs one ``scripts/deploy.sh`` deployment inside a loopback-only network namespace (as
bench_ros.py), waits for the trial to start, then samples the arena's and robot_1's main
threads with ``py-spy record --native --idle`` (native frames: rclpy's C++ and Fast DDS show
up by name). Prints, per process, the share of its wall time in each part of the loop (the
deepest matching frame of a sample decides: see ``PARTS``) and writes each one's collapsed
stacks (``NAME.txt``: what flamegraph.pl, speedscope and inferno read) into ``--out``. py-spy stops the process for
each sample, so the deployment runs slower while sampled; the shares are what to read.
Results: bench/README.md.
"""

from __future__ import annotations

import argparse
import collections
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_ros import BIN, _deploy, _world, domain_processes, rerun_isolated, ros_env

# (frame marker, part): the deepest frame of a stack that holds a marker names its part;
# within one frame the first marker listed here wins.
PARTS = (
    ("Executor.spin", "executor: rclpy / LeanExecutor Python"),
    ("LeanExecutor.", "executor: rclpy / LeanExecutor Python"),
    ("await_or_execute (", "executor: rclpy / LeanExecutor Python"),
    ("ArenaNode.", "node: arena Python (referee, bookkeeping)"),
    ("colcos_arena/node/", "node: arena Python (referee, bookkeeping)"),
    ("RobotNode.", "node: robot Python (pairing, bookkeeping)"),
    ("colcos_robot/node.py", "node: robot Python (pairing, bookkeeping)"),
    ("colcos_arena/", "model: arena simulation, referee, records (numpy)"),
    ("colcos_robot/controller.py", "model: controller step (numpy)"),
    ("colcos_interfaces_py/codec.py", "messages: build and decode (codec, message classes)"),
    ("Publisher.publish", "publish: rclpy + Fast DDS write"),
    ("Service.send_response", "publish: rclpy + Fast DDS write"),
    # The frames themselves, not the callbacks' ``Executor._take_*.<locals>._execute``
    # wrappers, and not rcl_wait_set_* (building the wait set is the executor's work).
    ("Executor._take_subscription (", "take: rclpy take + conversion to Python"),
    ("Executor._take_service (", "take: rclpy take + conversion to Python"),
    ("rcl_wait (", "waiting (blocked in rcl_wait)"),
)
OTHER = "other"


def parts(raw_lines: list[str]) -> collections.Counter[str]:
    """Samples per part of py-spy ``--format raw`` lines (``frame;frame;... count``)."""
    counts: collections.Counter[str] = collections.Counter()
    for line in raw_lines:
        stack, _, n = line.rstrip().rpartition(" ")
        if not stack:
            continue
        part = OTHER
        for frame in stack.split(";"):
            for marker, name in PARTS:
                if marker in frame:
                    part = name
                    break
        counts[part] += int(n)
    return counts


def _wait_for_start(log: Path, proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while "trial starts" not in (log.read_text(errors="replace") if log.exists() else ""):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"the deployment did not start (see {log})")
        time.sleep(0.1)


def _pid_of(pattern: bytes, domain: str) -> int:
    for pid, cmd in domain_processes(domain):
        if pattern in cmd and b"python" in cmd:
            return pid
    raise RuntimeError(f"no process {pattern.decode()!r} in domain {domain}")


def _record(spy: str, pid: int, seconds: int, rate: int,
            out: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen([spy, "record", "--native", "--idle", "--rate", str(rate),
                             "--duration", str(seconds), "--format", "raw", "-o", str(out),
                             "--pid", str(pid)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", type=int, default=6, help="robot processes (default 6)")
    parser.add_argument("--seconds", type=int, default=8,
                        help="wall seconds of samples (default 8)")
    parser.add_argument("--rate", type=int, default=100, help="samples a second (default 100)")
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for the collapsed stacks (default: a "
                        "temporary one, printed)")
    args = parser.parse_args()
    spy = shutil.which("py-spy", path=f"{BIN}:{os.environ.get('PATH', '')}")
    if spy is None:
        print("profile_ros: py-spy not found; install it with "
              f"{BIN / 'pip'} install 'colcos[bench]' (or py-spy==0.4.4)", file=sys.stderr)
        return 2
    if args.robots < 1 or args.seconds < 1 or args.rate < 1:
        print(f"profile_ros: --robots {args.robots}, --seconds {args.seconds}, --rate "
              f"{args.rate}: expected integers >= 1", file=sys.stderr)
        return 2
    code = rerun_isolated()
    if code is not None:
        return code
    out = args.out or Path(tempfile.mkdtemp(prefix="colcos-profile-"))
    out.mkdir(parents=True, exist_ok=True)
    domain = "43"
    env = ros_env(domain)
    # Long enough to outlast the samples even when slowed down by them.
    world = _world(args.robots, 20.0, 60.0 + 40.0 * args.seconds)
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          f"lockstep N = {args.robots} at 20 Hz, {args.seconds} s of samples at "
          f"{args.rate} Hz")
    with tempfile.TemporaryDirectory() as tmp:
        proc, run = _deploy(env, world, "profile", Path(tmp))
        try:
            _wait_for_start(run / "logs" / "arena.log", proc, 90.0)
            time.sleep(1.0)  # past the first steps
            pids = {"arena": _pid_of(b"colcos-arena", domain),
                    "robot_1": _pid_of(b"__ns:=/robot_1 ", domain)}
            spies = {name: _record(spy, pid, args.seconds, args.rate, out / f"{name}.txt")
                     for name, pid in pids.items()}
            for name, spied in spies.items():
                _, err = spied.communicate(timeout=args.seconds + 120)
                if spied.returncode:
                    raise RuntimeError(f"py-spy on {name} failed: {err.decode()[-500:]}")
        finally:
            proc.terminate()
            proc.wait(timeout=60)
    for name in pids:
        counts = parts((out / f"{name}.txt").read_text().splitlines())
        total = sum(counts.values())
        print(f"\n{name} (main thread, {total} samples):")
        for part, n in counts.most_common():
            print(f"   {100 * n / total:5.1f} %  {part}")
    print(f"\ncollapsed stacks (flamegraph.pl, speedscope, inferno read them): {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
