"""Cost of the ROS system: transport floor, lockstep step time and real-time factor, memory.

    .venv/bin/python bench/bench_ros.py          # N = 1, 6, 12, and real time at N = 12
    .venv/bin/python bench/bench_ros.py --full   # also N = 24, 48 in lockstep
    .venv/bin/python bench/bench_ros.py --sizes 48 --discovery server   # N = 48 starts
    .venv/bin/python bench/bench_ros.py --sizes 48 --discovery subnet   # (or multicast on lo)

It runs itself inside a loopback-only network namespace with its own /dev/shm (``unshare -n
-m``, as ./test.sh) with discovery on localhost; with ``--discovery server`` through
colcos-discovery-server on 127.0.0.1 (as ``deploy.sh --discovery-server``), or with
``--discovery subnet`` multicast discovery on that namespace's loopback (no packet can leave
it: it has no other interface). Either lifts the LOCALHOST range's limit of 32 processes. Every figure is also printed as a
ratio to a baseline measured in the same run (the ping-pong round trip between two rclpy
processes). Results: bench/README.md.
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

_ECHO = """
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from colcos_runtime import qos, rosmain
rosmain.init(None)
node = Node("echo")
pub = node.create_publisher(JointState, "/pong", qos.COMMAND_QOS)
node.create_subscription(JointState, "/ping", pub.publish, qos.COMMAND_QOS)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


_IMAGE_ACK = """
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from colcos_interfaces_py import names
from colcos_runtime import qos, rosmain
rosmain.init(None)
node = Node("image_ack")
pub = node.create_publisher(JointState, "/image_ack", qos.COMMAND_QOS)
def ack(image):
    pub.publish(JointState(header=image.header))
node.create_subscription(Image, names.PHEROMONE_IMAGE, ack, qos.PHEROMONE_IMAGE_QOS)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def _start_discovery_server(env: dict[str, str], log: Path) -> str:
    """Start colcos-discovery-server (stopped when this process exits); its address."""
    from colcos_runtime import discovery

    with open(log, "wb") as out:
        server = subprocess.Popen([str(BIN / "colcos-discovery-server")], env=env,
                                  stdout=out, stderr=subprocess.STDOUT)
    atexit.register(server.terminate)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so that atexit runs
    deadline = time.monotonic() + 30
    while "listening on" not in log.read_text(errors="replace"):
        if server.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"colcos-discovery-server did not start: {log.read_text()}")
        time.sleep(0.1)
    return discovery.address(discovery.port(env))


def _isolated() -> bool:
    names = [line.split(":")[0].strip()
             for line in Path("/proc/self/net/dev").read_text().splitlines()[2:]]
    return names == ["lo"]


def rerun_isolated(multicast: bool = False) -> int | None:
    """Run this script again inside a loopback-only network namespace with its own /dev/shm
    (as ./test.sh; with ``multicast``, multicast switched on for lo) and give its exit
    status; None when already inside one."""
    if _isolated():
        return None
    # A private /dev/shm too, so no other run's shared memory is met.
    script = ('mount -t tmpfs -o mode=1777 tmpfs /dev/shm && ip link set lo up && '
              + ('ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && '
                 if multicast else "") + 'exec "$0" "$@"')
    return subprocess.call(["unshare", "-n", "-m", "bash", "-c", script, sys.executable,
                            *sys.argv])


def _wait_matched(node: Any, pub: Any, answers: str) -> None:
    """Spin ``node`` until ``pub`` has a listener and someone publishes ``answers`` (at most
    30 s), then a moment more for the rest of discovery."""
    import rclpy

    deadline = time.monotonic() + 30
    while (pub.get_subscription_count() < 1 or not node.count_publishers(answers)) and \
            time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)


def ping_pong(env: dict[str, str], rounds: int = 400) -> list[float]:
    """Round trips (s) of a JointState to an echo process and back."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from colcos_runtime import qos, rosmain

    echo = subprocess.Popen([sys.executable, "-c", _ECHO], env=env)
    rosmain.init(None)
    node = Node("pinger")
    got: list[float] = []
    pub = node.create_publisher(JointState, "/ping", qos.COMMAND_QOS)
    node.create_subscription(JointState, "/pong", lambda m: got.append(time.perf_counter()),
                             qos.COMMAND_QOS)
    try:
        _wait_matched(node, pub, "/pong")
        trips = []
        for k in range(rounds + 20):
            got.clear()
            sent = time.perf_counter()
            pub.publish(JointState(name=["l", "r"], velocity=[0.0, float(k)]))
            while not got and time.perf_counter() - sent < 1.0:
                rclpy.spin_once(node, timeout_sec=0.0)
            if got and k >= 20:
                trips.append(got[0] - sent)
        return trips
    finally:
        node.destroy_node()
        rclpy.shutdown()
        echo.terminate()
        echo.wait(timeout=10)


def ros_env(domain: str, discovery_range: str = "LOCALHOST") -> dict[str, str]:
    """The environment of a benchmark's ROS processes: this venv's commands first, the
    discovery range (the scripts' LOCALHOST unless asked), its own ROS_DOMAIN_ID."""
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range,
                ROS_DOMAIN_ID=domain, PATH=f"{BIN}:{os.environ.get('PATH', '')}",
                PYTHONUNBUFFERED="1")


def _world(robots: int, rate_hz: float, t_out: float, timing: str = "lockstep") -> dict:
    spacing = min(0.22, 1.3 / robots)
    return {"robots": {"count": robots}, "goals": {"grid": [robots, 1],
                                                   "spacing_m": [spacing, 0.22]},
            "trial": {"control_rate_hz": rate_hz, "t_out_s": t_out, "seed": 1,
                      "timing": timing}}


def _memory_mb(pid: int) -> tuple[float, float]:
    """(resident, proportional) MB of a process: RSS counts every page it maps in full, PSS
    divides each shared page (libraries, shared memory) among the processes that map it."""
    try:
        fields = dict(line.split(":", 1) for line in
                      Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines()[1:])
        return int(fields["Rss"].split()[0]) / 1024, int(fields["Pss"].split()[0]) / 1024
    except (OSError, KeyError, ValueError):
        return 0.0, 0.0


def _deploy(env: dict[str, str], world: dict, tag: str,
            tmp: Path) -> tuple[subprocess.Popen[bytes], Path]:
    """Start scripts/deploy.sh on ``world``; (its process, the run directory)."""
    import yaml

    path = tmp / f"world-{tag}.yaml"
    path.write_text(yaml.safe_dump(world))
    out = tmp / f"run-{tag}"
    proc = subprocess.Popen([str(ROOT / "scripts" / "deploy.sh"), "--config", str(path),
                             "--out", str(out), "--no-plot"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return proc, out


def _result(out: Path) -> dict:
    """A finished deployment's result.json, or RuntimeError with the arena's first error."""
    if not (out / "result.json").exists():
        log = (out / "logs" / "arena.log").read_text(errors="replace").splitlines()
        raise RuntimeError(next((line for line in log if "ERROR" in line), "no result.json"))
    return json.loads((out / "result.json").read_text())


def domain_processes(domain: str) -> Iterator[tuple[int, bytes]]:
    """(pid, command line with spaces) of every running process whose environment has
    ``ROS_DOMAIN_ID=domain``."""
    mine = f"ROS_DOMAIN_ID={domain}".encode()
    for entry in Path("/proc").iterdir():
        try:
            cmd = (entry / "cmdline").read_bytes()
            ours = mine in (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if ours and entry.name.isdigit():
            yield int(entry.name), cmd.replace(b"\0", b" ")


def _children_cpu_s() -> float:
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def deployment(env: dict[str, str], robots: int, rate_hz: float, t_out: float,
               tmp: Path) -> tuple[dict, dict[str, float]]:
    """One lockstep deployment; (result.json, peak resident MB of the arena and a robot
    (and under "arena pss", "robot pss" their peak proportional MB),
    and under "cpu" the CPU seconds of all its processes, their start-up included)."""
    cpu = _children_cpu_s()
    proc, out = _deploy(env, _world(robots, rate_hz, t_out), str(robots), tmp)
    peak = {"arena": 0.0, "robot": 0.0, "arena pss": 0.0, "robot pss": 0.0}

    def sample() -> None:  # peak resident memory of this deployment's processes
        while proc.poll() is None:
            for pid, cmd in domain_processes(env["ROS_DOMAIN_ID"]):
                kind = "arena" if b"colcos-arena" in cmd else "robot" if \
                    b"colcos-robot" in cmd else None
                if kind:
                    rss, pss = _memory_mb(pid)
                    peak[kind] = max(peak[kind], rss)
                    peak[f"{kind} pss"] = max(peak[f"{kind} pss"], pss)
            time.sleep(0.2)
    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    proc.wait(timeout=600)
    watcher.join(timeout=5)
    peak["cpu"] = _children_cpu_s() - cpu
    return _result(out), peak


def realtime_latency(env: dict[str, str], robots: int, rate_hz: float, seconds: float,
                     tmp: Path) -> tuple[dict, list[float]]:
    """A real-time deployment; (result.json, sensor-to-command latencies in s).

    A latency is the time from a reading's stamp (the arena's clock when it published the
    reading) to this process receiving the robot's command that answers it (same host
    clock): arena to robot, the robot's step, robot to a listener.
    """
    import rclpy
    from sensor_msgs.msg import JointState

    from colcos_interfaces_py import codec, names
    from colcos_runtime import qos, rosmain

    rosmain.init(None)
    node = rclpy.create_node("latency_probe")
    latencies: list[float] = []

    def on_cmd(msg: JointState) -> None:
        now = node.get_clock().now().nanoseconds
        latencies.append((now - codec.stamp_ns(msg.header.stamp)) / 1e9)

    for i in range(1, robots + 1):
        node.create_subscription(JointState, names.robot_topic(f"robot_{i}", names.WHEEL_CMD),
                                 on_cmd, qos.COMMAND_QOS)
    proc, out = _deploy(env, _world(robots, rate_hz, seconds, "realtime"), f"rt-{robots}", tmp)
    while proc.poll() is None:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    return _result(out), latencies[robots * 2:]  # the first steps include the robots' matching


def _releasing_worlds(repeats: int) -> Iterator[tuple[Any, int]]:
    """(simulation, robot) ready for each release of ``repeats`` paper worlds: each world's
    six robots in a random order, one a step, standing still (zero wheels), the goals'
    layer already rendered once (it is cached after the first image, as in a run)."""
    import numpy as np

    from colcos_interfaces_py import world as world_config
    from colcos_arena.trial import Simulation
    from colcos_interfaces_py.spec import DEFAULT_SPEC

    cfg = world_config.load(None)
    order = np.random.default_rng(5)
    for k in range(repeats):
        sim = Simulation(cfg, [k + 1], DEFAULT_SPEC)
        sim.image(0)
        for robot in order.permutation(cfg.robots.count):
            sim.advance()
            yield sim, int(robot)


def _release(sim: Any, robot: int) -> None:
    if sim.release(0, robot) != (True, "released"):
        raise RuntimeError(f"robot {robot} could not release")


def release_to_image_ms(repeats: int = 5) -> tuple[float, float]:
    """The arena's own work from a release to the encoded 1920x1080 image: (median, max)
    ms over the releases of :func:`_releasing_worlds`, rendering after each, as the arena
    does."""
    from colcos_interfaces_py import codec

    times = []
    for sim, robot in _releasing_worlds(repeats):
        start = time.perf_counter()
        _release(sim, robot)
        codec.encode_rgb_image(sim.image(0), 0)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times), 1e3 * max(times)


def release_to_received_ms(env: dict[str, str],
                           repeats: int = 5) -> tuple[float, float, float]:
    """From a release to the image published (``publish`` returned: rendered, encoded and
    written with the arena's image QoS to a listener in another process), and to the image
    received there, end to end: the listener's take of 6 MB, plus its small answer (about
    half a ping-pong). (median to published, median and max to received) ms, over the
    releases of :func:`_releasing_worlds`."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import Image, JointState

    from colcos_interfaces_py import codec, names
    from colcos_runtime import qos, rosmain

    listener = subprocess.Popen([sys.executable, "-c", _IMAGE_ACK], env=env)
    rosmain.init(None)
    node = Node("image_source")
    pub = node.create_publisher(Image, names.PHEROMONE_IMAGE, qos.PHEROMONE_IMAGE_QOS)
    acked: list[int] = []
    node.create_subscription(JointState, "/image_ack",
                             lambda m: acked.append(codec.stamp_ns(m.header.stamp)),
                             qos.COMMAND_QOS)
    try:
        _wait_matched(node, pub, "/image_ack")
        times, published = [], []
        for stamp, (sim, robot) in enumerate(_releasing_worlds(repeats), start=1):
            start = time.perf_counter()
            _release(sim, robot)
            pub.publish(codec.encode_rgb_image(sim.image(0), stamp))
            published.append(time.perf_counter() - start)
            while stamp not in acked and time.perf_counter() - start < 5.0:
                rclpy.spin_once(node, timeout_sec=0.01)
            if stamp not in acked:
                raise RuntimeError("the listener did not receive the image within 5 s")
            times.append(time.perf_counter() - start)
        return (1e3 * statistics.median(published), 1e3 * statistics.median(times),
                1e3 * max(times))
    finally:
        node.destroy_node()
        rclpy.shutdown()
        listener.terminate()
        listener.wait(timeout=10)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--full", action="store_true", help="also N = 24 and 48")
    parser.add_argument("--sizes", type=int, nargs="*", help="lockstep sizes instead (e.g. 1)")
    parser.add_argument("--discovery", choices=("localhost", "server", "subnet"),
                        default="localhost",
                        help="localhost: the scripts' range (at most 32 processes find each "
                        "other); server: through colcos-discovery-server on 127.0.0.1 "
                        "(deploy.sh --discovery-server), for N > 30; subnet: multicast "
                        "discovery on the namespace's loopback (multicast switched on for lo)")
    args = parser.parse_args()
    code = rerun_isolated(multicast=args.discovery == "subnet")
    if code is not None:
        return code
    env = ros_env("42", "SUBNET" if args.discovery == "subnet" else "LOCALHOST")
    if args.discovery == "server":  # every process below is its client, as with deploy.sh
        log = Path(tempfile.mkdtemp(prefix="bench-ros-")) / "discovery_server.log"
        env["ROS_DISCOVERY_SERVER"] = _start_discovery_server(env, log)
    os.environ.update(env)
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; "
          f"loopback-only network namespace, discovery range {args.discovery}")
    # First, while none of the deployments' processes (which take seconds to exit) runs.
    image, worst = release_to_image_ms()
    trips = ping_pong(env)
    floor = statistics.median(trips)
    trips.sort()
    p99 = trips[int(0.99 * (len(trips) - 1))]
    print(f"\n1. Transport floor: rclpy ping-pong between two processes, {len(trips)} round "
          f"trips: p50 {floor * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms (= 1.0x)")
    published, received, received_worst = release_to_received_ms(env)  # also ahead of them

    print("\n2. Lockstep deployments (20 Hz control, 30 s of sim time)")
    sizes = args.sizes if args.sizes is not None else [1, 6, 12] + ([24, 48] if args.full else [])
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            try:
                record, peak = deployment(env, n, 20.0, 30.0, Path(tmp))
            except RuntimeError as err:  # e.g. N = 48: see bench/README.md
                print(f"   N = {n:2d}: did not start: {err}")
                continue
            steps = round(record["sim_time_s"] / record["control_period_s"]) + 1
            step_s = record["wall_time_s"] / steps
            print(f"   N = {n:2d}: real-time factor {record['real_time_factor']:6.1f}x, "
                  f"step {step_s * 1e3:6.2f} ms = {step_s / floor:5.1f}x the ping-pong, "
                  f"resident memory arena {peak['arena']:5.0f} MB, robot {peak['robot']:4.0f} MB "
                  f"(proportional: {peak['arena pss']:.0f} and {peak['robot pss']:.0f} MB), "
                  f"CPU {peak['cpu']:5.1f} s (all processes, start-up included)")
        rate, seconds = 20.0, 30.0
        record, lat = realtime_latency(env, 12, rate, seconds, Path(tmp))
        lat.sort()
        p50, p99 = statistics.median(lat), lat[int(0.99 * (len(lat) - 1))]
        missed = sum(t > 1 / rate for t in lat)
        print(f"\n3. Real time, N = 12 at {rate:.0f} Hz for {seconds:.0f} s: "
              f"{len(lat)} commands, sensor-to-command latency p50 {p50 * 1e3:.2f} ms "
              f"({p50 / floor:.1f}x the ping-pong), p99 {p99 * 1e3:.2f} ms; {missed} later "
              f"than one period; the arena counted {record['late_commands']} late commands, "
              f"real-time factor {record['real_time_factor']:.3f}")
    print(f"\n4. Release to the encoded 1920x1080 image, in the arena process (30 releases, "
          f"robots in random order): median {image:.1f} ms (= {image / (floor * 1e3):.0f}x the "
          f"ping-pong), max {worst:.1f} ms; published to a listener in another process: median "
          f"{published:.1f} ms; received there (and its small answer back): median "
          f"{received:.1f} ms, max {received_worst:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
