"""A robot process that dies and is restarted with the same name rejoins the trial; what it
had released stays released, and a second release call deposits nothing."""

from __future__ import annotations

import json
import signal
from pathlib import Path

from support import BIN
from rosprobe import FakeRobot, spin_all
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
from test_system_deployment import wait_for_line, write_world

from colcos_interfaces_py import names
from colcos_interfaces_py.release import Refusal
from colcos_runtime import qos

WORLD = {"arena": {"pixels_x": 286, "pixels_y": 160},  # small images: cheap to watch
         "robots": {"count": 2, "poses": [[0.2, 0.2, 0.0], [0.2, 0.6, 0.0]]},
         "goals": {"positions": [[1.0, 0.4], [1.2, 0.4]]},
         "trial": {"t_out_s": 300.0, "response_timeout_s": 1.0}}


def test_restarted_robot_rejoins_and_never_deposits_twice(procs, tmp_path: Path, ros_env):
    domain = int(ros_env["ROS_DOMAIN_ID"])
    world = write_world(tmp_path, WORLD)
    out = tmp_path / "run"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(out)])
    first = FakeRobot("robot_1", domain)  # stands still: may release
    other = FakeRobot("robot_2", domain)
    other.command = (1.0, -1.0)  # turns on the spot: never stops, never leaves
    images: list[int] = []
    other.node.create_subscription(Image, names.PHEROMONE_IMAGE,
                                   lambda m: images.append(len(m.data)), qos.PHEROMONE_IMAGE_QOS)
    second = None
    try:
        parts = [first, other]
        assert spin_all(parts, lambda: len(first.stamps) >= 3 and images, 60.0), (
            arena.log_path.read_text())
        released = first.client.call_async(Trigger.Request())
        assert spin_all(parts, released.done, 10.0)
        assert (released.result().success, released.result().message) == (True, "released")
        assert spin_all(parts, lambda: len(images) == 2, 10.0)  # the repellent is drawn
        # robot_1's process dies: the arena marks it unresponsive and goes on with robot_2.
        first.close()
        parts = [other]
        assert spin_all(parts, lambda: "robot_1 did not answer" in arena.log_path.read_text(),
                        20.0), arena.log_path.read_text()
        # Restarted with the same name: it answers the readings and rejoins.
        second = FakeRobot("robot_1", domain)
        parts = [second, other]
        assert spin_all(parts, lambda: "robot_1 answers again" in arena.log_path.read_text(),
                        30.0), arena.log_path.read_text()
        seen = len(second.stamps)
        assert spin_all(parts, lambda: len(second.stamps) >= seen + 3, 10.0)
        again = second.client.call_async(Trigger.Request())
        assert spin_all(parts, again.done, 10.0)
        assert (again.result().success, again.result().message) == (False,
                                                                    Refusal.ALREADY_RELEASED.value)
        steps = len(other.stamps)
        assert spin_all(parts, lambda: len(other.stamps) >= steps + 5, 10.0)
        assert len(images) == 2  # no second deposit: the screen never changed again
    finally:
        for part in (first, other, second):
            if part is not None:
                part.close()
    arena.send_signal(signal.SIGINT)
    assert arena.wait(timeout=20) == 130
    record = json.loads((out / "result.json").read_text())
    robot_1 = record["robots"][0]
    assert (robot_1["name"], robot_1["released"], robot_1["responsive"]) == (
        "robot_1", True, True)
    assert robot_1["lost_time_s"] is not None and robot_1["rejoined_time_s"] is not None
    assert robot_1["release_time_s"] < robot_1["lost_time_s"] < robot_1["rejoined_time_s"]
    wait_for_line(arena.log_path, "rejoined where it stands", 1.0)
