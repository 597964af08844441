"""colcos-serial-bridge against fake robots on a pseudo-terminal, alone and with colcos-robot."""

from __future__ import annotations

import math
import os
import select
import signal
import struct
import threading
import time
import tty
from collections.abc import Callable

import numpy as np
import pytest
from support import BIN
from diagnostic_msgs.msg import DiagnosticArray
from rosprobe import _Participant
from sensor_msgs.msg import Image, JointState, LaserScan
from test_rig_frames import wire_telemetry

from colcos_arena.node.publish import status_array
from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_interfaces_py.spec import DEFAULT_SPEC

ZERO = {"front": (0, 0, 0), "back": (0, 0, 0), "left": (0, 0, 0), "right": (0, 0, 0)}


class FakeRadio:
    """The robots' side of the radio: a pty master that speaks the frame format.

    Command frames (36 bytes) are split and unpacked by hand, independently of colcos_rig.
    ``answer(robot_id)`` gives the telemetry frame to send for a ``DR`` request (or None).
    """

    def __init__(self, answer: Callable[[int], bytes | None] | None = None) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.answer = answer
        self.commands: list[tuple[int, bytes, tuple[float, float]]] = []
        self.requests: list[int] = []
        self.lock = threading.Lock()
        self.running = True
        self.buffer = b""
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def send(self, data: bytes) -> None:
        os.write(self.master, data)

    def _loop(self) -> None:
        while self.running:
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if not ready:
                continue
            try:
                self.buffer += os.read(self.master, 4096)
            except OSError:
                return
            while len(self.buffer) >= 36:
                start = self.buffer.find(b"\x01\xfe")
                if start < 0 or len(self.buffer) - start < 36:
                    break
                frame, self.buffer = self.buffer[start:start + 36], self.buffer[start + 36:]
                assert frame[-2:] == b"\xfe\x01", frame.hex()
                robot_id = frame[2]
                if frame[7:10] == b"MWS":
                    speeds = struct.unpack_from("<2f", frame, 10)
                    assert frame[18:34] == bytes(16)
                    with self.lock:
                        self.commands.append((robot_id, b"MWS", speeds))
                elif frame[7:9] == b"DR":
                    assert frame[9] == 1 and frame[10:34] == bytes(24)
                    with self.lock:
                        self.requests.append(robot_id)
                    reply = self.answer(robot_id) if self.answer else None
                    if reply is not None:
                        self.send(reply)
                else:
                    raise AssertionError(f"unexpected opcode in {frame.hex()}")

    def wheel_commands(self) -> list[tuple[int, tuple[float, float]]]:
        with self.lock:
            return [(rid, speeds) for rid, op, speeds in self.commands if op == b"MWS"]

    def close(self) -> None:
        self.running = False
        self.thread.join(timeout=1.0)
        os.close(self.master)
        os.close(self.slave)


class Listener(_Participant):
    """Subscribes to the bridge's robot topics and its status; publishes wheel commands."""

    def __init__(self, domain: int, robots: tuple[str, ...]) -> None:
        super().__init__("listener", domain)
        self.colour: dict[str, list[Image]] = {r: [] for r in robots}
        self.prox: dict[str, list[LaserScan]] = {r: [] for r in robots}
        self.status: dict[str, str] = {}
        self.subs = [self.node.create_subscription(
            DiagnosticArray, "/serial_bridge/status", self._on_status, qos.STATUS_QOS)]
        self.cmd_pubs = {}
        for r in robots:
            self.subs.append(self.node.create_subscription(
                Image, names.robot_topic(r, names.COLOUR_SENSORS),
                lambda m, r=r: self.colour[r].append(m), qos.SENSOR_QOS))
            self.subs.append(self.node.create_subscription(
                LaserScan, names.robot_topic(r, names.PROXIMITY),
                lambda m, r=r: self.prox[r].append(m), qos.SENSOR_QOS))
            self.cmd_pubs[r] = self.node.create_publisher(
                JointState, names.robot_topic(r, names.WHEEL_CMD), qos.COMMAND_QOS)

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.status = {kv.key: kv.value for kv in msg.status[0].values}


@pytest.fixture
def radio():
    r = FakeRadio()
    yield r
    r.close()


def test_bridge_decodes_telemetry_skips_malformed_and_writes_commands(procs, ros_env, radio):
    bridge = procs.start("bridge", [str(BIN / "colcos-serial-bridge"), "--port", radio.path,
                                    "--robot", "robot_1=7", "--robot", "robot_2=9",
                                    "--no-follow-trial",
                                    "--poll-rate-hz", "0", "--status-period-s", "0.1"])
    ear = Listener(int(ros_env["ROS_DOMAIN_ID"]), ("robot_1", "robot_2"))
    try:
        assert ear.spin_until(lambda: all(
            p.get_subscription_count() == 1 for p in ear.cmd_pubs.values())
            and ear.node.count_publishers("/robot_2/proximity") == 1, 20.0), "no bridge"
        assert ear.spin_until(lambda: "frames" in ear.status, 5.0)
        colour_a = dict(ZERO, front=(1, 2, 3), back=(400, 500, 600), left=(7, 8, 9),
                        right=(30000, 40000, 50000))
        colour_b = dict(ZERO, left=(0, 0, 32000))
        # Robot 9: left IR 1000 counts over ambient -> 0.02 m; right 250 -> 0.04 m.
        radio.send(wire_telemetry(7, colour_a) + b"\x55\x01"
                   + wire_telemetry(7, colour_a, trailer=b"\x00\x00")
                   + wire_telemetry(9, colour_a)[:70] + b"\xfe\x01"
                   + wire_telemetry(42, colour_a)
                   + wire_telemetry(9, colour_b, ir_on=(1100, 5, 300), ir_off=(100, 5, 50))
                   + wire_telemetry(7, colour_b))
        assert ear.spin_until(lambda: len(ear.colour["robot_1"]) == 2
                              and len(ear.prox["robot_2"]) == 1
                              and ear.status.get("unknown_id") == "1", 10.0), ear.status
        r1 = [codec.decode_colour_sensors(m).tolist() for m in ear.colour["robot_1"]]
        assert r1 == [[[7, 8, 9, 24], [1, 2, 3, 6], [30000, 40000, 50000, 65535],
                       [400, 500, 600, 1500]],
                      [[0, 0, 32000, 32000], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]]
        assert [codec.decode_colour_sensors(m).tolist() for m in ear.colour["robot_2"]] == [
            [[0, 0, 32000, 32000], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]]
        angles, ranges = codec.decode_proximity(ear.prox["robot_2"][0])
        assert ranges.tolist() == [np.float32(0.04), math.inf, np.float32(0.02)]
        assert angles.tolist() == pytest.approx([-math.radians(40), 0.0, math.radians(40)])
        assert ear.prox["robot_2"][0].header.stamp == ear.colour["robot_2"][0].header.stamp
        assert ear.prox["robot_1"][0].header.frame_id == "robot_1/base_link"
        stamps = [codec.stamp_ns(m.header.stamp) for m in ear.colour["robot_1"]]
        assert stamps[0] < stamps[1]
        status = ear.status
        assert {k: status[k] for k in ("frames", "bad_trailer", "short_frame", "unknown_id",
                                       "unknown_ids", "telemetry robot_1",
                                       "telemetry robot_2")} == {
            "frames": "4", "bad_trailer": "1", "short_frame": "1", "unknown_id": "1",
            "unknown_ids": "42", "telemetry robot_1": "2", "telemetry robot_2": "1"}

        ear.cmd_pubs["robot_2"].publish(codec.encode_wheel_cmd(5, 1.25, -3.5))
        ear.cmd_pubs["robot_1"].publish(codec.encode_wheel_cmd(6, math.nan, 0.0))
        ear.cmd_pubs["robot_1"].publish(codec.encode_wheel_cmd(7, -0.1, 9.75))
        assert ear.spin_until(lambda: len(radio.wheel_commands()) == 2
                              and ear.status.get("bad_commands") == "1", 10.0)
        assert radio.wheel_commands() == [(9, (1.25, -3.5)), (7, (np.float32(-0.1), 9.75))]
    finally:
        ear.close()
    os.killpg(bridge.pid, signal.SIGTERM)
    assert bridge.wait(timeout=10) == 0
    # Stopping sends zero wheel speeds to every robot of the port.
    deadline = time.monotonic() + 2.0
    while len(radio.wheel_commands()) < 4 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert radio.wheel_commands()[2:] == [(7, (0.0, 0.0)), (9, (0.0, 0.0))]
    log = bridge.log_path.read_text()
    assert "robot_1: bad wheel_cmd not sent: wheel_cmd: left_wheel velocity nan" in log


def _arena_status(state: str) -> DiagnosticArray:
    return status_array({names.STATUS_STATE: state, names.STATUS_SIM_TIME: "0.000"},
                        warn=False, hardware_id="rig", stamp=0)


def test_readings_and_commands_pass_only_while_the_arena_trial_runs(procs, ros_env, radio):
    bridge = procs.start("bridge", [str(BIN / "colcos-serial-bridge"), "--port", radio.path,
                                    "--robot", "robot_1=7", "--robot", "robot_2=9",
                                    "--poll-rate-hz", "0", "--status-period-s", "0.1"])
    ear = Listener(int(ros_env["ROS_DOMAIN_ID"]), ("robot_1", "robot_2"))
    arena = ear.node.create_publisher(DiagnosticArray, names.ARENA_STATUS, qos.STATUS_QOS)
    telemetry = wire_telemetry(7, dict(ZERO, front=(1, 2, 3)))
    try:
        assert ear.spin_until(lambda: all(
            p.get_subscription_count() == 1 for p in ear.cmd_pubs.values())
            and arena.get_subscription_count() == 1 and "frames" in ear.status, 20.0)
        arena.publish(_arena_status("waiting"))
        radio.send(telemetry)
        ear.cmd_pubs["robot_1"].publish(codec.encode_wheel_cmd(1, 2.0, 2.0))
        assert ear.spin_until(lambda: ear.status.get("held_readings") == "1"
                              and ear.status.get("held_commands") == "1", 10.0), ear.status
        arena.publish(_arena_status("running"))
        assert ear.spin_until(lambda: "trial runs" in bridge.log_path.read_text(), 10.0)
        radio.send(telemetry)
        assert ear.spin_until(lambda: len(ear.colour["robot_1"]) == 1, 10.0), ear.status
        ear.cmd_pubs["robot_1"].publish(codec.encode_wheel_cmd(2, 1.5, -1.5))
        assert ear.spin_until(lambda: len(radio.wheel_commands()) == 1, 10.0)
        arena.publish(_arena_status("finished"))
        # The trial's end stops every robot of the port; later commands stay on the PC.
        assert ear.spin_until(lambda: len(radio.wheel_commands()) == 3, 10.0)
        ear.cmd_pubs["robot_2"].publish(codec.encode_wheel_cmd(3, 4.0, 4.0))
        radio.send(telemetry)
        assert ear.spin_until(lambda: ear.status.get("held_readings") == "2"
                              and ear.status.get("held_commands") == "2", 10.0), ear.status
        assert radio.wheel_commands() == [(7, (1.5, -1.5)), (7, (0.0, 0.0)), (9, (0.0, 0.0))]
        assert len(ear.colour["robot_1"]) == 1 and not ear.colour["robot_2"]
    finally:
        ear.close()
    log = bridge.log_path.read_text()
    assert "the arena's trial is finished: stopping every robot" in log


def test_robot_controller_drives_through_the_bridge(procs, ros_env):
    """Unchanged colcos-robot: telemetry in through the pty, its commands out as MWS frames."""
    script: list[bytes] = []
    sent: list[bytes] = []

    def answer(robot_id: int) -> bytes | None:
        if robot_id != 3 or not script:
            return None
        sent.append(script.pop(0))
        return sent[-1]

    radio = FakeRadio(answer)
    try:
        procs.start("bridge", [str(BIN / "colcos-serial-bridge"), "--port", radio.path,
                               "--robot", "robot_1=3", "--poll-rate-hz", "20",
                               "--no-follow-trial"])
        procs.start("robot", [str(BIN / "colcos-robot"), "--no-repellent", "--ros-args",
                              "-r", "__ns:=/robot_1"])
        probe = _Participant("probe", int(ros_env["ROS_DOMAIN_ID"]))
        try:
            # The robot subscribes to its sensors once it hears the bridge.
            assert probe.spin_until(lambda: probe.node.count_subscribers(
                "/robot_1/proximity") == 1 and probe.node.count_subscribers(
                "/robot_1/colour_sensors") == 1, 30.0), "robot never subscribed"
        finally:
            probe.close()
        # The bridge polls from its start, but under load its first poll can come after the
        # robot has subscribed (CI saw none yet at that moment): wait for one.
        deadline = time.monotonic() + 10.0
        while not radio.requests.count(3) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert radio.requests.count(3) > 0, "the bridge never polled robot 3"
        assert not radio.wheel_commands()  # no reading yet (the script is empty): no command
        free = wire_telemetry(3, ZERO)
        # The bridge may match the robot's subscriptions later than the probe saw them:
        # readings before that are lost (as on the rig), so warm up until one is answered.
        deadline = time.monotonic() + 10.0
        while not radio.wheel_commands() and time.monotonic() < deadline:
            if not script:
                script.append(free)
            time.sleep(0.02)
        assert radio.wheel_commands(), "the robot never answered through the bridge"
        time.sleep(0.3)
        warm = len(radio.wheel_commands())
        # Left IR sensor sees an obstacle 2 cm away (ref 1000 counts at 2 cm).
        left_obstacle = wire_telemetry(3, ZERO, ir_on=(1000, 0, 0))
        first = len(sent)
        script.extend([free, free, left_obstacle])
        deadline = time.monotonic() + 10.0
        while len(radio.wheel_commands()) < warm + 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.3)  # nothing more may come: one command per reading
        commands = radio.wheel_commands()
        assert len(sent) - first == 3 and len(commands) == warm + 3, commands
        for robot_id, (left, right) in commands[:-1]:
            assert robot_id == 3
            assert DEFAULT_SPEC.wheel_radius_m * (left + right) / 2 == pytest.approx(0.04,
                                                                                   abs=1e-7)
        # Obstacle on the left: an on-the-spot turn to the right at the 3 rad/s cap.
        assert commands[-1][0] == 3
        left, right = commands[-1][1]
        assert left == pytest.approx(4.5, abs=1e-5) and right == -left
    finally:
        radio.close()
