"""The colcos Fast DDS profile: named for every colcos process, read by Fast DDS, valid."""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from conftest import ROOT

from colcos_interfaces_py import dds

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_use_profile_names_the_colcos_file_unless_one_is_named():
    env: dict[str, str] = {}
    assert dds.use_profile(env) == str(dds.PROFILE)
    assert env == {"FASTRTPS_DEFAULT_PROFILES_FILE": str(dds.PROFILE)}
    mine = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/my_fastdds.xml"}
    assert dds.use_profile(mine) == "/etc/my_fastdds.xml"
    assert mine == {"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/my_fastdds.xml"}


def _duration(element: ET.Element) -> float:
    return int(element.findtext("f:sec", namespaces=NS)) + int(
        element.findtext("f:nanosec", namespaces=NS)) / 1e9


def test_the_profile_sets_a_100_ms_heartbeat_and_immediate_acknowledgements():
    root = ET.parse(dds.PROFILE).getroot()
    writer = root.find("f:data_writer[@is_default_profile='true']", NS)
    reader = root.find("f:data_reader[@is_default_profile='true']", NS)
    assert _duration(writer.find("f:times/f:heartbeatPeriod", NS)) == 0.1
    assert _duration(writer.find("f:times/f:nackResponseDelay", NS)) == 0.0
    assert _duration(reader.find("f:times/f:heartbeatResponseDelay", NS)) == 0.0
    # Nothing else: transports, QoS and discovery stay as ROS and the environment set them.
    assert [child.tag.split("}")[1] for child in root] == ["data_writer", "data_reader"]


def test_every_colcos_process_initialises_through_rosmain_init():
    calls = [str(path.relative_to(ROOT))
             for path in sorted((ROOT / "src").rglob("*.py"))
             for line in path.read_text().splitlines() if re.search(r"\brclpy\.init\(", line)]
    assert calls == ["src/colcos_interfaces_py/rosmain.py"]


PARTICIPANT = ("from std_msgs.msg import String\n"
               "import rclpy\n"
               "from colcos_interfaces_py import rosmain\n"
               "rosmain.init(None)\n"
               "node = rclpy.create_node('profile_check')\n"
               "node.create_publisher(String, '/t', 10)\n"
               "node.create_subscription(String, '/t', lambda m: None, 10)\n"
               "print('created', flush=True)\n")


def _start_participant(env: dict[str, str]) -> str:
    done = subprocess.run([sys.executable, "-c", PARTICIPANT], env=env, capture_output=True,
                          text=True, timeout=60, cwd=ROOT, check=False)
    assert done.returncode == 0, done.stderr
    return done.stdout + done.stderr


def test_fast_dds_reads_the_profile_without_error(ros_env):
    env = {k: v for k, v in ros_env.items() if k != dds.PROFILE_ENV}  # as a user's shell
    out = _start_participant(env)
    assert "created" in out and "XMLPARSER" not in out, out


def test_control_a_broken_profile_is_reported_by_fast_dds(ros_env, tmp_path: Path):
    """Shows the check above can fail: Fast DDS does read the file the variable names."""
    broken = tmp_path / "broken.xml"
    broken.write_text(dds.PROFILE.read_text().replace("heartbeatPeriod", "heartbeatPeriodX"))
    out = _start_participant({**ros_env, dds.PROFILE_ENV: str(broken)})
    assert "Invalid element found into 'writerTimesType'. Name: heartbeatPeriodX" in out, out
