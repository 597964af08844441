"""colcos-foxglove driven by Foxglove's own client libraries from npm (tests/foxglove_js:
@foxglove/ws-protocol, @foxglove/rosmsg, @foxglove/rosmsg2-serialization), connected before
the arena starts, beside a 2-robot deployment."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState

from colcos_bag.definitions import full_definition
from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from rosprobe import ThreadedParticipant
from support import BIN, ROOT
from test_view_foxglove import CONTRACT_TOPICS, QUICK_WORLD, start_bridge

JS = ROOT / "tests" / "foxglove_js"
CACHE = ROOT / ".cache" / "foxglove-js"  # test.sh's npm ci, before its network namespace
DECODED = {  # topic: (type, QoS) of the messages compared with a ROS subscriber's
    "/robot_1/tracked_pose": (PoseStamped, qos.POSE_QOS),
    "/robot_1/colour_sensors": (Image, qos.SENSOR_QOS),
    "/robot_1/wheel_cmd": (JointState, qos.COMMAND_QOS),
    names.ARENA_STATUS: (DiagnosticArray, qos.STATUS_QOS),
}
TOPICS = {**CONTRACT_TOPICS, "/robot_1/wheel_cmd": "sensor_msgs/msg/JointState",
          "/robot_2/wheel_cmd": "sensor_msgs/msg/JointState"}
DERIVED = {names.SCENE_CHANNEL: "foxglove.SceneUpdate",
           names.TF_CHANNEL: "foxglove.FrameTransforms",
           names.SCREEN_JPEG_CHANNEL: "foxglove.CompressedImage"}


def node_client() -> str:
    """The node executable, once Foxglove's npm packages are installed (else skip or fail)."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: Foxglove's npm client (tests/foxglove_js) runs "
                    "on it")
    lock = JS / "package-lock.json"
    installed = CACHE / "installed.json"
    if not installed.is_file() or installed.read_bytes() != lock.read_bytes():
        log = CACHE / "npm-ci.log"
        said = (f"npm ci said: {log.read_text(errors='replace')[-600:]}" if log.is_file()
                else "no npm ci ran (./test.sh runs it where node and npm are installed)")
        pytest.fail(f"Foxglove's npm client is not installed in {CACHE} for {lock} "
                    f"(./test.sh installs it with npm ci before it enters its network "
                    f"namespace): {said}")
    return node


class JsClient:
    """tests/foxglove_js/client.cjs offering ``subprotocol``: its JSON lines as records."""

    def __init__(self, node: str, url: str, subprotocol: str, topics: list[str]) -> None:
        env = {**os.environ, "NODE_PATH": str(CACHE / "node_modules")}
        self.proc = subprocess.Popen([node, str(JS / "client.cjs"), url, subprotocol, *topics],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env)
        self.records: list[dict[str, Any]] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.records.append(json.loads(line))

    def ops(self, op: str) -> list[dict[str, Any]]:
        return [r for r in list(self.records) if r["op"] == op]

    def poll(self, until: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not until():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True

    def close(self) -> str:
        """Ends the client; its stderr."""
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.reader.join(timeout=5)
        assert self.proc.stderr is not None
        return self.proc.stderr.read()


def plain(value: Any) -> Any:
    """A ROS message as the npm client writes it: fields by name, arrays as lists, a byte as
    a number, non-finite floats as their JavaScript names."""
    if hasattr(value, "get_fields_and_field_types"):
        return {f: plain(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if isinstance(value, bytes):
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return [plain(v) for v in value]
    return value


class Probe(ThreadedParticipant):
    """A ROS subscriber of the compared topics (topic: stamp: messages) and /clock."""

    def __init__(self, domain: int) -> None:
        super().__init__("js_probe", domain)
        self.got: dict[str, dict[int, list[Any]]] = defaultdict(lambda: defaultdict(list))
        self.clock: list[int] = []
        self.subs = [self.node.create_subscription(
            Clock, names.CLOCK, lambda m: self.clock.append(codec.stamp_ns(m.clock)),
            qos.CLOCK_QOS)]
        for topic, (cls, profile) in DECODED.items():
            self.subs.append(self.node.create_subscription(cls, topic, self._keep(topic),
                                                           profile))
        self.start()

    def _keep(self, topic: str) -> Callable[[Any], None]:
        def keep(msg: Any) -> None:
            self.got[topic][codec.stamp_ns(msg.header.stamp)].append(plain(msg))
        return keep


def test_foxglove_npm_client_connected_before_the_arena(procs, tmp_path):
    node = node_client()
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(QUICK_WORLD), encoding="utf-8")
    bridge, url = start_bridge(procs, "--world", str(world))
    # A client offering only the older subprotocol is refused at the upgrade.
    old = JsClient(node, url, "foxglove.websocket.v1", [])
    assert old.proc.wait(timeout=20) == 0
    assert (old.records, old.close()) == ([{"op": "refused", "status": 400}], "")
    probe = Probe(int(procs.env["ROS_DOMAIN_ID"]))
    client = JsClient(node, url, "foxglove.sdk.v1", list(DECODED))
    try:
        assert client.poll(lambda: bool(client.ops("serverInfo")), 20.0), client.records
        # At a quarter of real time the trial's 1.8 s of sim time take 7.2 s: time for the
        # bridge to find the robots' topics (every 0.5 s) and the client to subscribe to
        # their commands while the trial runs (at full speed it can be over in 0.5 s).
        arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                      "--out", str(tmp_path / "run"), "--pace", "0.25"])
        advertised = lambda: {c["topic"]: c for c in client.ops("advertise")}  # noqa: E731
        assert client.poll(lambda: set(CONTRACT_TOPICS) <= set(advertised()), 30.0)
        time.sleep(1.0)  # the bridge's subscriptions match the arena's publishers
        for i in (1, 2):
            procs.start(f"robot_{i}", [str(BIN / "colcos-robot"), "--config", str(world),
                                       "--ros-args", "-r", f"__ns:=/robot_{i}"])
        assert arena.wait(timeout=120) == 0, arena.log_path.read_text()
        # Its topics go once the deployment ends: everything forwarded has arrived.
        assert client.poll(lambda: names.CLOCK not in _live(client), 30.0)
    finally:
        stderr = client.close()
        probe.close()
    assert stderr == ""
    assert [r["protocol"] for r in client.ops("open")] == ["foxglove.sdk.v1"]
    (info,) = client.ops("serverInfo")
    assert (info["name"], sorted(info["capabilities"]), info["supportedEncodings"]) == (
        "colcos", ["time"], ["cdr"])
    channels = {c["topic"]: c for c in client.ops("advertise")}
    for topic, typename in TOPICS.items():
        c = channels[topic]
        assert (c["encoding"], c["schemaName"], c["schemaEncoding"], c["schema"]) == (
            "cdr", typename, "ros2msg", full_definition(typename)), topic
    assert {t: (channels[t]["schemaName"], channels[t]["encoding"],
                channels[t]["schemaEncoding"]) for t in DERIVED} == {
        t: (schema, "protobuf", "protobuf") for t, schema in DERIVED.items()}
    # Every decoded message is one a ROS subscriber got with the same stamp.
    messages = client.ops("message")
    for topic in DECODED:
        decoded = [r["message"] for r in messages if r["topic"] == topic]
        assert decoded, f"nothing decoded on {topic}"
        for msg in decoded:
            stamp = msg["header"]["stamp"]["sec"] * 10**9 + msg["header"]["stamp"]["nanosec"]
            assert msg in probe.got[topic][stamp], (topic, msg)
    assert len([r for r in messages if r["topic"] == "/robot_1/tracked_pose"]) > 5
    # Sim time only: every time broadcast and every log time is a /clock time, in order.
    clock = set(probe.clock)
    times = [int(r["timestamp"]) for r in client.ops("time")]
    log_times = [int(r["logTime"]) for r in messages]
    assert times and set(times) <= clock and times == sorted(times)
    assert set(log_times) <= clock and log_times == sorted(log_times)
    assert max(times) == max(clock)
    assert bridge.poll() is None


def _live(client: JsClient) -> set[str]:
    """The topics advertised and not unadvertised since."""
    live: dict[int, str] = {}
    for r in list(client.records):
        if r["op"] == "advertise":
            live[r["id"]] = r["topic"]
        elif r["op"] == "unadvertise":
            for channel in r["channelIds"]:
                live.pop(channel, None)
    return set(live.values())
