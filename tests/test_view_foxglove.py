"""colcos-foxglove beside a 2-robot deployment, watched by a Foxglove WebSocket client."""

from __future__ import annotations

import math
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import rclpy
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from colcos_bag.definitions import full_definition
from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_view.scene import STATE_RGB
from foxglove_client import FoxgloveClient, protobuf_class
from rosprobe import ThreadedParticipant
from sockets import descendants, free_port, listening
from support import BIN, ROOT, Processes

# Two robots 8 cm from their goals, facing them: a trial of a few seconds of sim time.
QUICK_WORLD = {
    "robots": {"count": 2, "poses": [[0.525, 0.40, 0.0], [0.905, 0.40, 3.14159]]},
    "goals": {"grid": [2, 1]},
    "trial": {"t_out_s": 60.0},
}
POSE_TOPIC = "/robot_1/tracked_pose"
CONTRACT_TOPICS = {
    names.CLOCK: "rosgraph_msgs/msg/Clock",
    names.PHEROMONE_IMAGE: "sensor_msgs/msg/Image",
    names.ARENA_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    **{f"/robot_{i}/{names.TRACKED_POSE}": "geometry_msgs/msg/PoseStamped" for i in (1, 2)},
    **{f"/robot_{i}/{names.COLOUR_SENSORS}": "sensor_msgs/msg/Image" for i in (1, 2)},
    **{f"/robot_{i}/{names.PROXIMITY}": "sensor_msgs/msg/LaserScan" for i in (1, 2)},
}


class PoseProbe(ThreadedParticipant):
    """A ROS subscriber of robot_1's tracked pose (stamp: message)."""

    def __init__(self, domain: int) -> None:
        super().__init__("pose_probe", domain)
        self.poses: dict[int, PoseStamped] = {}
        self.sub = self.node.create_subscription(
            PoseStamped, POSE_TOPIC,
            lambda m: self.poses.__setitem__(codec.stamp_ns(m.header.stamp), m),
            qos.POSE_QOS)
        self.start()


def start_bridge(procs: Processes, *args: str) -> tuple[object, str]:
    port = free_port()
    bridge = procs.start("foxglove", [str(BIN / "colcos-foxglove"), "--port", str(port),
                                      *args])
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if "Foxglove WebSocket server on" in bridge.log_path.read_text(errors="replace"):
            return bridge, f"ws://127.0.0.1:{port}"
        assert bridge.poll() is None, bridge.log_path.read_text()
        time.sleep(0.1)
    raise AssertionError(bridge.log_path.read_text())


@pytest.fixture
def client_beside_a_deployment(procs, tmp_path):
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(QUICK_WORLD), encoding="utf-8")
    out = tmp_path / "run"
    # Waits for its robots; at real time the trial's 1.8 s of sim time give the server's
    # clock (5 broadcasts a second) several /clock times to follow (at full speed, on a
    # loaded machine, the bridge can take the first /clock and no other before the end).
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(out), "--pace", "1"])
    bridge, url = start_bridge(procs, "--world", str(world))
    probe = PoseProbe(int(procs.env["ROS_DOMAIN_ID"]))
    client = FoxgloveClient(url)
    try:
        yield procs, world, out, arena, bridge, url, client, probe
    finally:
        client.close()
        probe.close()


def test_the_bridge_forwards_the_graph_and_the_scene(client_beside_a_deployment):
    procs, world, out, arena, bridge, url, client, probe = client_beside_a_deployment
    assert client.poll(lambda: set(CONTRACT_TOPICS) <= set(client.channels), 30.0), \
        sorted(client.channels)
    info = client.server_info
    assert (info["name"], "time" in info["capabilities"],
            "clientPublish" in info["capabilities"], info["supportedEncodings"]) == (
        "colcos", True, False, ["cdr"])
    for topic, typename in CONTRACT_TOPICS.items():
        channel = client.channels[topic]
        assert (channel["encoding"], channel["schemaName"], channel["schemaEncoding"],
                channel["schema"]) == ("cdr", typename, "ros2msg", full_definition(typename))
    assert not any("/_" in t for t in client.channels)  # hidden topics stay hidden
    for derived in (names.SCENE_CHANNEL, names.TF_CHANNEL, names.SCREEN_JPEG_CHANNEL):
        assert derived in client.channels
    # The probe compares poses stamp for stamp: it must have found the arena's publisher too.
    deadline = time.monotonic() + 20.0
    while probe.node.count_publishers(POSE_TOPIC) != 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert probe.node.count_publishers(POSE_TOPIC) == 1
    client.subscribe(POSE_TOPIC)
    client.subscribe(names.SCENE_CHANNEL)
    client.subscribe(names.SCREEN_JPEG_CHANNEL)
    time.sleep(1.0)  # the bridge's subscriptions match the arena's publishers
    for i in (1, 2):
        procs.start(f"robot_{i}", [str(BIN / "colcos-robot"), "--config", str(world),
                                   "--ros-args", "-r", f"__ns:=/robot_{i}"])
    assert arena.wait(timeout=120) == 0, arena.log_path.read_text()
    # Every forwarded pose is the CDR of a pose a ROS subscriber got, stamp for stamp.
    assert client.poll(lambda: len(client.messages.get(POSE_TOPIC, [])) > 5, 10.0)
    forwarded = [deserialize_message(data, PoseStamped)
                 for _, data in client.messages[POSE_TOPIC]]
    for msg in forwarded:
        assert msg == probe.poses[codec.stamp_ns(msg.header.stamp)]
    assert len({codec.stamp_ns(m.header.stamp) for m in forwarded}) == len(forwarded)
    # The scene's robots end at the last tracked poses, released, on their goals.
    scene_class = protobuf_class(client.channels[names.SCENE_CHANNEL])
    last = probe.poses[max(probe.poses)]

    def settled() -> bool:
        frames = client.messages.get(names.SCENE_CHANNEL, [])
        if not frames:
            return False
        robots = {e.id: e for e in scene_class.FromString(frames[-1][1]).entities}
        return ("robot_1" in robots and robots["robot_1"].cylinders[0].pose.position.x
                == last.pose.position.x and robots["robot_1"].texts[0].text.endswith(
                    "released"))
    assert client.poll(settled, 10.0)
    update = scene_class.FromString(client.messages[names.SCENE_CHANNEL][-1][1])
    entities = {e.id: e for e in update.entities}
    assert set(entities) == {"arena", "goal_0", "goal_1", "robot_1", "robot_2"}
    body = entities["robot_1"].cylinders[0]
    assert (body.pose.position.x, body.pose.position.y) == (last.pose.position.x,
                                                            last.pose.position.y)
    heading = 2 * math.atan2(body.pose.orientation.z, body.pose.orientation.w)
    assert math.isclose(math.remainder(heading - codec.decode_pose(last)[2], math.tau), 0.0,
                        abs_tol=1e-9)
    colour = body.color
    assert (round(colour.r * 255), round(colour.g * 255), round(colour.b * 255)) == \
        STATE_RGB["released"]
    assert sorted(e.cylinders[0].color.g > 0.8 for k, e in entities.items()
                  if k.startswith("goal_")) == [True, True]  # both goals held
    # The screen's JPEG (sent again every second: this client's backlog of 32 overflowed
    # while it did not read during the deployment).
    assert client.poll(lambda: bool(client.messages.get(names.SCREEN_JPEG_CHANNEL)), 5.0), \
        "no JPEG of the screen"
    jpeg_class = protobuf_class(client.channels[names.SCREEN_JPEG_CHANNEL])
    image = jpeg_class.FromString(client.messages[names.SCREEN_JPEG_CHANNEL][-1][1])
    decoded = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR)
    assert (image.format, decoded.shape) == ("jpeg", (270, 480, 3))  # 1920 x 1080 at 480
    # Sim time: the server's clock follows /clock.
    assert client.times and max(client.times) > 0
    # The deployment ends: its topics go.
    assert client.poll(lambda: not set(CONTRACT_TOPICS) & set(client.channels), 30.0), \
        sorted(client.channels)
    assert set(CONTRACT_TOPICS) <= set(client.gone)
    # A client that comes after the last change gets the scene and the screen all the same.
    late = FoxgloveClient(url)
    try:
        assert late.poll(lambda: {names.SCENE_CHANNEL, names.SCREEN_JPEG_CHANNEL}
                         <= set(late.channels), 10.0)
        late.subscribe(names.SCENE_CHANNEL)
        late.subscribe(names.SCREEN_JPEG_CHANNEL)
        assert late.poll(lambda: names.SCENE_CHANNEL in late.messages
                         and names.SCREEN_JPEG_CHANNEL in late.messages, 3.0)
        last_scene = scene_class.FromString(late.messages[names.SCENE_CHANNEL][-1][1])
        assert {e.id for e in last_scene.entities} == set(entities)
        assert jpeg_class.FromString(
            late.messages[names.SCREEN_JPEG_CHANNEL][-1][1]).data == image.data
    finally:
        late.close()
    assert bridge.poll() is None
    assert {host for host, _ in listening(bridge.pid)} == {"127.0.0.1"}


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for {pid}")


FRAMES = 100  # full-HD screens: 100 x 5.9 MiB sent to a client that never reads
BOUND_MB = 300  # the default backlog (32) holds ~190 MiB of them; all 100 are 590 MiB


def test_a_client_that_never_reads_does_not_grow_the_bridge(procs):
    bridge, url = start_bridge(procs)  # the default backlog
    context = Context()
    rclpy.init(context=context, domain_id=int(procs.env["ROS_DOMAIN_ID"]))
    node = Node("screen", context=context)
    client = None
    try:
        pixels = np.random.default_rng(3).integers(0, 256, (1080, 1920, 3), dtype=np.uint8)
        first = codec.encode_rgb_image(pixels, 0)
        pub = node.create_publisher(type(first), names.PHEROMONE_IMAGE,
                                    qos.PHEROMONE_IMAGE_QOS)
        pub.publish(first)
        client = FoxgloveClient(url)
        assert client.poll(lambda: names.PHEROMONE_IMAGE in client.channels, 30.0)
        client.subscribe(names.PHEROMONE_IMAGE)
        assert client.poll(lambda: bool(client.messages), 20.0)  # the bridge forwards
        before = rss_mb(bridge.pid)
        for k in range(1, FRAMES + 1):  # and from here on the client reads nothing
            pub.publish(codec.encode_rgb_image(pixels, k * 1_000_000))
            time.sleep(0.03)
        time.sleep(2.0)
        grown = rss_mb(bridge.pid) - before
        assert bridge.poll() is None
        assert grown < BOUND_MB, f"the bridge grew {grown:.0f} MiB"
        # Meanwhile it serves others: a second client gets the next frame at once.
        other = FoxgloveClient(url)
        try:
            assert other.poll(lambda: names.PHEROMONE_IMAGE in other.channels, 10.0)
            other.subscribe(names.PHEROMONE_IMAGE)
            time.sleep(0.5)  # its subscription reaches the server
            pub.publish(codec.encode_rgb_image(pixels, (FRAMES + 1) * 1_000_000))
            assert other.poll(lambda: bool(other.messages), 10.0)
            assert [codec.stamp_ns(deserialize_message(data, type(first)).header.stamp)
                    for _, data in other.messages[names.PHEROMONE_IMAGE]] == [
                (FRAMES + 1) * 1_000_000]
        finally:
            other.close()
    finally:
        if client is not None:
            client.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_deploy_foxglove_serves_a_paced_run_and_stops_the_bridge(procs, tmp_path):
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(QUICK_WORLD), encoding="utf-8")
    port = free_port()
    deploy = subprocess.Popen(
        [str(ROOT / "scripts" / "deploy.sh"), "--config", str(world), "--out",
         str(tmp_path / "run"), "--no-plot", "--foxglove-port", str(port), "--pace", "0.25"],
        env=procs.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)
    procs.started.append(deploy)  # type: ignore[arg-type]
    assert deploy.stdout is not None
    for line in deploy.stdout:
        if line.startswith("deploy: Foxglove on"):
            assert line == (f"deploy: Foxglove on ws://127.0.0.1:{port} (Open connection > "
                            "Foxglove WebSocket; layout docs/foxglove/colcos.json)\n")
            break
    else:
        raise AssertionError(deploy.stderr.read() if deploy.stderr else "")
    # At a quarter of real time the trial's 1.8 s of sim time take 7.2 s: time enough for the
    # bridge to discover the arena (0.05-2.7 s on localhost) while it runs.
    client = FoxgloveClient(f"ws://127.0.0.1:{port}")
    try:
        assert client.poll(lambda: names.SCENE_CHANNEL in client.channels, 10.0)
        client.subscribe(names.SCENE_CHANNEL)
        scene_class = protobuf_class(client.channels[names.SCENE_CHANNEL])

        def robots_seen() -> bool:
            return any({"robot_1", "robot_2"} <= {e.id for e in scene_class.FromString(
                data).entities} for _, data in client.messages.get(names.SCENE_CHANNEL, []))
        assert client.poll(robots_seen, 60.0)
        rest, err = deploy.communicate(timeout=120)
    finally:
        client.close()
    assert deploy.returncode == 0, err
    assert "SUCCESS" in rest
    bridges = [p for p in descendants(deploy.pid) if p != deploy.pid]
    assert bridges == []  # deploy.sh stopped colcos-foxglove with the others
    # The bridge takes the clients' time from the world deploy.sh gives it (lockstep: sim).
    log = (tmp_path / "run" / "logs" / "foxglove.log").read_text(encoding="utf-8")
    assert "clients' time: sim time from /clock\n" in log


def test_deploy_refuses_a_bad_foxglove_port(procs, tmp_path):
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--foxglove-port", "http",
                      "--out", str(tmp_path / "run")], 60)
    assert (done.returncode, done.stderr) == (
        2, "deploy.sh: --foxglove-port 'http': expected a TCP port 0-65535\n")
    assert not (tmp_path / "run").exists()


def test_sixty_topics_at_once_are_all_advertised_to_a_connected_client(procs):
    """The server's control queue is as long as the backlog (32) and a client whose control
    queue fills is disconnected: topics that appear at once are advertised a few a tick."""
    bridge, url = start_bridge(procs)
    client = FoxgloveClient(url)
    context = Context()
    rclpy.init(context=context, domain_id=int(procs.env["ROS_DOMAIN_ID"]))
    node = Node("many", context=context)
    try:
        from std_msgs.msg import String
        assert client.poll(lambda: bool(client.server_info), 10.0)
        topics = {f"/many/topic_{k}" for k in range(60)}
        for topic in sorted(topics):
            node.create_publisher(String, topic, 10)
        assert client.poll(lambda: topics <= set(client.channels), 30.0), \
            sorted(topics - set(client.channels))
        client.ws.ping().wait(5.0)  # still connected
        assert bridge.poll() is None
    finally:
        client.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
