"""The launcher under faults (SIGINT, a dead arena) and proof that no packet leaves loopback."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

from support import ROOT
from test_system_deployment import wait_for_line

DEPLOY = str(ROOT / "scripts" / "deploy.sh")


def processes_in_domain(domain: str) -> list[int]:
    """PIDs of live processes whose environment has ROS_DOMAIN_ID=domain (orphans)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            env = (entry / "environ").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().split(")")[-1].split()[0]
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in env and state != "Z":
            found.append(int(entry.name))
    return found


def test_deploy_sigint_stops_every_child_within_5_s_and_leaves_no_orphan(procs, tmp_path,
                                                                          ros_env):
    out = tmp_path / "run"
    deploy = procs.start("deploy", [DEPLOY, "--out", str(out), "--robots", "4", "--seed", "4"])
    wait_for_line(out / "logs" / "arena.log", "trial starts", 60.0)
    time.sleep(0.5)
    sent = time.monotonic()
    deploy.send_signal(signal.SIGINT)
    assert deploy.wait(timeout=10) == 130
    assert time.monotonic() - sent < 5.0
    assert processes_in_domain(ros_env["ROS_DOMAIN_ID"]) == []
    record = json.loads((out / "result.json").read_text())
    assert (record["interrupted"], record["success"]) == (True, False)
    assert "interrupted" in deploy.log_path.read_text()


def test_dead_arena_makes_the_launcher_exit_nonzero_naming_it_and_stop_robots(procs,
                                                                               tmp_path,
                                                                               ros_env):
    out = tmp_path / "run"
    deploy = procs.start("deploy", [DEPLOY, "--out", str(out), "--robots", "2", "--seed", "4",
                                    "--no-plot"])
    wait_for_line(out / "logs" / "arena.log", "trial starts", 60.0)
    time.sleep(0.5)
    arena = [pid for pid in processes_in_domain(ros_env["ROS_DOMAIN_ID"])
             if b"colcos-arena" in Path(f"/proc/{pid}/cmdline").read_bytes()]
    assert len(arena) == 1
    # (A robot left running would hold still: test_arena_faults; deploy.sh stops them.)
    os.kill(arena[0], signal.SIGKILL)
    rc = deploy.wait(timeout=30)
    log = deploy.log_path.read_text()
    assert rc == 137, log  # the arena's own status (killed by SIGKILL)
    assert "the arena exited with status 137" in log
    assert processes_in_domain(ros_env["ROS_DOMAIN_ID"]) == []
    assert not (out / "result.json").exists()


def _interface_counters(dev_text: str) -> dict[str, tuple[int, int]]:
    """(rx packets, tx packets) per interface from a /proc/net/dev dump."""
    counters = {}
    for line in dev_text.splitlines()[2:]:
        if ":" not in line:
            break
        name, data = line.split(":", 1)
        fields = data.split()
        counters[name.strip()] = (int(fields[1]), int(fields[9]))
    return counters


def _run_with_a_second_interface(procs, command: str, timeout: float) -> dict:
    """Packets each interface sent and received while ``command`` ran, in a fresh namespace
    with lo and a veth 'LAN' (IPv6 off, multicast routed to it)."""
    script = ("set -e; ip link set lo up; ip link add lan0 type veth peer name lan1; "
              "for dev in lan0 lan1; do sysctl -qw net.ipv6.conf.$dev.disable_ipv6=1; done; "
              "ip addr add 10.77.0.1/24 dev lan0; ip link set lan1 up; ip link set lan0 up; "
              "ip route add 224.0.0.0/4 dev lan0; sleep 0.5; cat /proc/net/dev; "
              f"{{ {command}; }} || true; cat /proc/net/dev")
    done = procs.run(["unshare", "-n", "bash", "-c", script], timeout)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    first = done.stdout.index("Inter-|")
    second = done.stdout.index("Inter-|", first + 1)
    before = _interface_counters(done.stdout[first:second])
    after = _interface_counters(done.stdout[second:])
    return {name: (after[name][0] - before[name][0], after[name][1] - before[name][1])
            for name in after}


def test_no_packet_leaves_loopback_during_a_deployment(procs, tmp_path):
    counters = _run_with_a_second_interface(
        procs, f"{DEPLOY} --out {tmp_path / 'run'} --robots 2 --seed 1 --no-plot >/dev/null",
        120.0)
    assert counters["lo"][1] > 1000  # the deployment did talk, over loopback
    assert counters["lan0"][1] == 0, counters
    assert json.loads((tmp_path / "run" / "result.json").read_text())["success"] is True


def test_the_leak_check_sees_multicast_when_discovery_is_not_localhost(procs):
    # Control for the test above: the same namespace with discovery on the subnet does send
    # packets out of lan0, so a zero count there means something.
    talker = ("ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET timeout 4 "
              f"{ROOT / '.venv' / 'bin' / 'python'} -c "
              "'import rclpy, time; rclpy.init(); n = rclpy.create_node(\"leaky\"); "
              "time.sleep(3)' || true")
    counters = _run_with_a_second_interface(procs, talker, 60.0)
    assert counters["lan0"][1] > 0, counters
