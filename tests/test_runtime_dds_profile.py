"""The colcos Fast DDS profile: named for every colcos process, read by Fast DDS, valid."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from support import ROOT

from colcos_runtime import dds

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
    assert calls == ["src/colcos_runtime/rosmain.py"]


PARTICIPANT = ("from std_msgs.msg import String\n"
               "import rclpy\n"
               "from colcos_runtime import rosmain\n"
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


_HANDLERS = """
import json, tempfile
from pathlib import Path
import rclpy
import rclpy.executors
from colcos_interfaces_py import world as config
from colcos_arena.node.arena import ArenaNode
from colcos_runtime import rosmain
from colcos_interfaces_py.controller_params import ControllerParams
from colcos_robot.node import RobotNode
rosmain.init(["x", "--ros-args", "-r", "__ns:=/robot_1"])
arena = ArenaNode(config.load(None, {"robots.count": 2, "goals.grid": [2, 1]}),
                  Path(tempfile.mkdtemp()))
robot = RobotNode(ControllerParams(), 0.2)
executor = rclpy.executors.SingleThreadedExecutor()
executor.add_node(arena)
executor.add_node(robot)
for _ in range(400):  # until the robot has found the arena and subscribed to its sensors
    executor.spin_once(timeout_sec=0.025)
    if robot.subs:
        break
def count(entities):
    return [len(e.event_handlers) for e in entities]
ends = arena.endpoints
print(json.dumps({
    "per_robot": count(ends.colour_pubs + ends.prox_pubs + ends.pose_pubs + ends.cmd_subs),
    "shared": count([ends.clock_pub, ends.image_pub, ends.status_pub]),
    "robot": count([robot.cmd_pub, *robot.subs]),
}))
"""


def test_per_step_endpoints_have_no_qos_event_handlers(ros_env):
    # Each handler is a waitable on every spin of the executor; dropping the defaults on the
    # per-robot endpoints gave 1.25-1.4x the lockstep real-time factor (bench/README.md).
    done = subprocess.run([sys.executable, "-c", _HANDLERS], env=ros_env, capture_output=True,
                          text=True, timeout=60, cwd=ROOT, check=False)
    assert done.returncode == 0, done.stderr
    counts = json.loads(done.stdout.strip().splitlines()[-1])
    assert counts["per_robot"] == [0] * 8
    assert counts["robot"] == [0, 0, 0]  # wheel_cmd, colour_sensors, proximity
    assert counts["shared"] == [2, 2, 2]  # rclpy's defaults: incompatible QoS and type
