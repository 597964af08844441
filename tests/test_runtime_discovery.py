"""colcos-discovery-server and deploy.sh --discovery-server: more than 32 processes on one
host, every packet on loopback."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from support import BIN, ROOT
from test_bag_record import assert_complete
from test_bag_record import deploy as deploy_recorded
from test_system_deployment import wait_for_line

from colcos_interfaces_py import world as world_config
from colcos_experiments import engine
from colcos_arena import result
from colcos_runtime import discovery

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_port_is_11811_plus_the_domain_and_the_address_is_loopback():
    assert discovery.port({}) == 11811
    assert discovery.port({"ROS_DOMAIN_ID": ""}) == 11811
    assert discovery.port({"ROS_DOMAIN_ID": "42"}) == 11853
    assert discovery.address(11853) == "127.0.0.1:11853"


@pytest.mark.parametrize("bad", ["x", "-1", "233", "1.5"])
def test_a_bad_domain_id_is_refused_with_its_value(bad):
    with pytest.raises(ValueError, match=re.escape(f"ROS_DOMAIN_ID = {bad!r}: expected an "
                                                   "integer 0 .. 232")):
        discovery.port({"ROS_DOMAIN_ID": bad})


def test_the_server_profile_is_server_0_on_loopback_udp_only_with_colcos_settings():
    root = ET.fromstring(discovery.server_profile(11900))
    part = root.find("f:participant[@is_default_profile='true']/f:rtps", NS)
    assert part.findtext("f:prefix", namespaces=NS) == "44.53.00.5f.45.50.52.4f.53.49.4d.41"
    assert part.findtext("f:builtin/f:discovery_config/f:discoveryProtocol",
                         namespaces=NS) == "SERVER"
    locator = part.find("f:builtin/f:metatrafficUnicastLocatorList/f:locator/f:udpv4", NS)
    assert (locator.findtext("f:address", namespaces=NS),
            locator.findtext("f:port", namespaces=NS)) == ("127.0.0.1", "11900")
    assert part.findtext("f:useBuiltinTransports", namespaces=NS) == "false"
    assert [t.text for t in part.findall("f:userTransports/f:transport_id", NS)] == [
        "colcos_loopback_udp"]
    transport = root.find("f:transport_descriptors/f:transport_descriptor", NS)
    assert transport.findtext("f:type", namespaces=NS) == "UDPv4"
    assert [a.text for a in transport.findall("f:interfaceWhiteList/f:address", NS)] == [
        "127.0.0.1"]
    # colcos' own writer and reader settings (fastdds.xml) come along.
    assert root.find("f:data_writer/f:times/f:heartbeatPeriod/f:nanosec", NS).text == \
        "100000000"
    assert root.find("f:data_reader/f:times/f:heartbeatResponseDelay/f:sec", NS).text == "0"


def _udp_sockets(pid: int) -> list[str]:
    out = subprocess.run(["ss", "-H", "-u", "-a", "-n", "-p"], capture_output=True,
                         text=True, check=True).stdout
    return sorted(line.split()[3] for line in out.splitlines() if f"pid={pid}," in line)


def test_the_server_listens_on_its_port_and_binds_udp_on_127_0_0_1_only(procs, ros_env):
    port = 11811 + int(ros_env["ROS_DOMAIN_ID"])
    address = subprocess.run([str(BIN / "colcos-discovery-server"), "--address"],
                             env=ros_env, capture_output=True, text=True, check=True)
    assert address.stdout == f"127.0.0.1:{port}\n"
    server = procs.start("server", [str(BIN / "colcos-discovery-server")])
    wait_for_line(server.log_path, f"discovery server listening on 127.0.0.1:{port}", 30)
    sockets = _udp_sockets(server.pid)
    assert f"127.0.0.1:{port}" in sockets
    assert sockets and all(s.startswith("127.0.0.1:") for s in sockets), sockets
    # A second server in the same domain says why it cannot start.
    second = procs.run([str(BIN / "colcos-discovery-server")], timeout=60)
    assert second.returncode == 1
    assert (f"colcos-discovery-server: cannot serve discovery on 127.0.0.1:{port}: is "
            "another discovery server running in this ROS_DOMAIN_ID?") in second.stderr
    assert "Traceback" not in second.stderr


def test_deploy_discovery_server_runs_and_records_two_robots_through_it(procs, tmp_path):
    """Also the recorder: a plain client of the server would learn no one else's topics."""
    out = tmp_path / "run"
    record = deploy_recorded(procs, out, "--robots", "2", "--discovery-server")
    assert record["success"] is True
    port = 11811 + int(procs.env["ROS_DOMAIN_ID"])
    assert f"discovery server listening on 127.0.0.1:{port}" in (
        out / "logs" / "discovery_server.log").read_text()
    assert_complete(out / "bag", record)  # every reading, pose, command and tick
    assert _servers_of(procs.env["ROS_DOMAIN_ID"]) == []


def _servers_of(domain: str, name: bytes = b"colcos-discovery-server") -> list[int]:
    """Live processes of this test's ROS domain whose command line holds ``name``."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            cmd = (entry / "cmdline").read_bytes()
            env = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if name in cmd and f"ROS_DOMAIN_ID={domain}".encode() in env:
            found.append(int(entry.name))
    return found


def test_a_hangup_of_deploy_sh_leaves_no_server_arena_or_robot(procs, tmp_path):
    out = tmp_path / "run"
    deploy = procs.start("deploy", [str(ROOT / "scripts" / "deploy.sh"), "--robots", "2",
                                    "--out", str(out), "--no-plot", "--discovery-server"])
    domain = procs.env["ROS_DOMAIN_ID"]
    wait_for_line(out / "logs" / "arena.log", "t =", 60)  # the trial runs
    assert _servers_of(domain) != []
    deploy.send_signal(signal.SIGHUP)
    assert deploy.wait(timeout=15) == 129
    assert "interrupted" in deploy.log_path.read_text()
    for name in (b"colcos-discovery-server", b"colcos-arena", b"colcos-robot"):
        assert _servers_of(domain, name) == [], name


def test_34_robot_processes_find_the_arena_through_the_server_that_deploy_starts(
        procs, tmp_path):
    """Beyond the LOCALHOST range's 32 peers (bench/README.md) deploy.sh starts the server
    by itself: every robot answers every step, and the run equals the batch engine's."""
    robots = 34
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump({
        "robots": {"count": robots},
        "goals": {"grid": [robots, 1], "spacing_m": [round(1.3 / robots, 6), 0.22]},
        "trial": {"t_out_s": 2.0, "seed": 4, "startup_timeout_s": 150.0}}))
    out = tmp_path / "run"
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--config", str(world), "--out",
                      str(out), "--no-plot"], timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert ("deploy: 34 robots are more than the LOCALHOST discovery range finds; using "
            "--discovery-server") in done.stdout
    assert "deploy: discovery through the server on 127.0.0.1:" in done.stdout
    record = json.loads((out / "result.json").read_text())
    assert len(record["robots"]) == robots
    assert [r["name"] for r in record["robots"] if r.get("lost_time_s") is not None] == []
    batch = result.trial_record(engine.run(world_config.load(world, {}), [4]).sim, 0).to_json()
    ros = result.reproducible_part(record)
    for key in batch:
        assert ros[key] == batch[key], key
    assert _servers_of(procs.env["ROS_DOMAIN_ID"]) == []  # it went with the others
