"""Robots on another host: arena and robots in two network namespaces joined by a veth pair.

Each side discovers the other only through ROS_STATIC_PEERS (discovery range LOCALHOST, no
multicast), over the link. Samples may still go through shared memory: both namespaces
share /dev/shm, and in the LOCALHOST range rmw_fastrtps adds its shared-memory transport
whatever FASTDDS_BUILTIN_TRANSPORTS says (docs/rig.md).
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from support import ROOT, Processes, loopback_only

from colcos_interfaces_py import world as world_config
from colcos_experiments import engine
from colcos_arena import result

ARENA_IP, ROBOTS_IP = "10.99.0.1", "10.99.0.2"
# Two robots 8 cm from their goals, facing them: a few seconds of sim time (lockstep).
QUICK_WORLD = {
    "robots": {"count": 2, "poses": [[0.525, 0.40, 0.0], [0.905, 0.40, 3.14159]]},
    "goals": {"grid": [2, 1]},
    "trial": {"t_out_s": 60.0, "startup_timeout_s": 30.0},
}


@dataclass
class Host:
    """A network namespace held open by a sleeping process, with one veth end."""

    pid: int
    device: str
    address: str

    def enter(self, *argv: str) -> list[str]:
        return ["nsenter", "-t", str(self.pid), "-n", *argv]

    def net_dev(self) -> dict[str, list[int]]:
        """/proc/net/dev of the namespace: interface -> counters (rx 0-7, tx 8-15)."""
        out = subprocess.run(self.enter("cat", "/proc/self/net/dev"), capture_output=True,
                             text=True, check=True).stdout
        rows = (line.split(":") for line in out.splitlines()[2:])
        return {name.strip(): [int(v) for v in counters.split()] for name, counters in rows}

    def tx_packets(self) -> int:
        return self.net_dev()[self.device][9]


def _run(*argv: str) -> None:
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise AssertionError(f"{' '.join(argv)} failed: {done.stderr.strip()}")


@pytest.fixture
def two_hosts() -> Iterator[tuple[Host, Host]]:
    """Two fresh network namespaces joined by a veth pair; gone (with the pair) afterwards."""
    if not loopback_only():
        pytest.fail("run through ./test.sh: the veth pair is made inside the test's own "
                    "loopback-only namespace")
    tag = f"{os.getpid() % 100000}"
    holders = [subprocess.Popen(["unshare", "-n", "sleep", "300"], start_new_session=True)
               for _ in range(2)]
    try:
        own = os.readlink("/proc/self/ns/net")
        deadline = time.monotonic() + 5.0  # moving a device must wait until each has its own
        while any(os.readlink(f"/proc/{h.pid}/ns/net") == own for h in holders):
            if time.monotonic() > deadline:
                raise AssertionError("unshare -n did not make a new network namespace")
            time.sleep(0.01)
        hosts = (Host(holders[0].pid, f"cva{tag}", ARENA_IP),
                 Host(holders[1].pid, f"cvb{tag}", ROBOTS_IP))
        _run("ip", "link", "add", hosts[0].device, "type", "veth", "peer", "name",
             hosts[1].device)
        for host in hosts:
            _run("ip", "link", "set", host.device, "netns", str(host.pid))
            _run(*host.enter("ip", "link", "set", "lo", "up"))
            _run(*host.enter("ip", "addr", "add", f"{host.address}/24", "dev", host.device))
            _run(*host.enter("ip", "link", "set", host.device, "up"))
        yield hosts
    finally:
        for holder in holders:  # the namespaces, and the veth pair with them, go away
            holder.kill()
            holder.wait()
        subprocess.run(["ip", "link", "delete", f"cva{tag}"], capture_output=True, check=False)
    assert loopback_only(), "the test's namespace must stay loopback-only"


def _ros(host: Host, peers: str, script: str, *args: str) -> list[str]:
    return host.enter("env", f"ROS_STATIC_PEERS={peers}",
                      "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST",
                      "FASTDDS_BUILTIN_TRANSPORTS=UDPv4", str(ROOT / "scripts" / script), *args)


def _deploy(procs: Processes, hosts: tuple[Host, Host], world: Path, out: Path,
            peers: str) -> tuple[int, float]:
    arena_host, robot_host = hosts
    started = time.monotonic()
    arena = procs.start("arena", _ros(arena_host, peers, "arena.sh", "--config", str(world),
                                      "--out", str(out)))
    for i in (1, 2):
        procs.start(f"robot_{i}", _ros(robot_host, peers, "robot.sh", str(i), "1",
                                       "--config", str(world)))
    code = arena.wait(timeout=60)
    return code, time.monotonic() - started


def test_arena_and_robots_on_two_hosts_complete_a_deployment(procs, tmp_path, two_hosts):
    assert sorted(two_hosts[0].net_dev()) == sorted(["lo", two_hosts[0].device])
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(QUICK_WORLD), encoding="utf-8")
    out = tmp_path / "run"
    before = two_hosts[0].tx_packets()
    code, wall = _deploy(procs, two_hosts, world, out, f"{ARENA_IP};{ROBOTS_IP}")
    assert code == 0, (procs.logs / "arena.log").read_text()
    record = json.loads((out / "result.json").read_text())
    assert record["success"] is True, record["reason"]
    assert [r["state"] for r in record["robots"]] == ["released", "released"]
    # The same trial as on one host: equal to the batch engine, bit for bit.
    batch = result.trial_record(engine.run(world_config.load(world), [1]).sim, 0).to_json()
    ros = result.reproducible_part(record)
    assert {k: ros[k] for k in batch} == batch
    # Everything went over the link (the only way between the namespaces).
    assert two_hosts[0].tx_packets() - before > 100
    print(f"two-host deployment: {wall:.1f} s wall, sim {record['sim_time_s']} s")


def test_without_static_peers_the_hosts_do_not_find_each_other(procs, tmp_path, two_hosts):
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump({**QUICK_WORLD, "trial": {"startup_timeout_s": 2.0}}),
                     encoding="utf-8")
    code, _ = _deploy(procs, two_hosts, world, tmp_path / "run", "")
    assert code == 1
    assert ("missing robots robot_1, robot_2"
            in (procs.logs / "arena.log").read_text())
