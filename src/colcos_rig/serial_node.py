"""``colcos-serial-bridge``: one radio port <-> the colour_sensors, proximity and wheel_cmd
topics of every robot on it.

A reader thread moves bytes from the port into a queue and wakes the executor through a
guard condition; decoding, publishing and writing happen in executor callbacks. On
shutdown every robot is sent zero wheel speeds.
"""

from __future__ import annotations

import argparse
import functools
import sys
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import serial
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState, LaserScan

from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_interfaces_py.errors import InterfaceError, MessageFormatError
from colcos_runtime.commands import own_args
from colcos_runtime.rosmain import spin_node
from colcos_rig.bridge import Bridge, BridgeConfig, TrialGate, load_config, parse_assignment
from colcos_rig.errors import ConfigError, FrameError, RigError


class SerialBridgeNode(Node):
    """Publishes each robot's readings from its telemetry; writes its wheel commands."""

    def __init__(self, config: BridgeConfig, port: serial.Serial) -> None:
        super().__init__(names.SERIAL_BRIDGE_NODE)
        self.bridge = Bridge(config)
        self.port = port
        self.settings = config.settings
        self.chunks: deque[bytes] = deque()
        self.warned: set[str] = set()
        self.last_stamp: dict[str, int] = {}
        self.colour_pubs = {}
        self.prox_pubs = {}
        self.subs = []
        for name, _ in config.robots:
            self.colour_pubs[name] = self.create_publisher(
                Image, names.robot_topic(name, names.COLOUR_SENSORS), qos.SENSOR_QOS)
            self.prox_pubs[name] = self.create_publisher(
                LaserScan, names.robot_topic(name, names.PROXIMITY), qos.SENSOR_QOS)
            self.subs.append(self.create_subscription(
                JointState, names.robot_topic(name, names.WHEEL_CMD),
                functools.partial(self._on_wheel_cmd, name), qos.COMMAND_QOS))
        self.status_pub = self.create_publisher(DiagnosticArray, names.NODE_STATUS,
                                                qos.STATUS_QOS)
        self.gate = TrialGate(self.settings.follow_trial)
        if self.gate.follow:
            self.subs.append(self.create_subscription(DiagnosticArray, names.ARENA_STATUS,
                                                      self._on_arena_status, qos.STATUS_QOS))
        self.wake = self.create_guard_condition(self._drain)
        self.status_timer = self.create_timer(self.settings.status_period_s,
                                              self._publish_status)
        self.poll_timer = None
        if self.settings.poll_rate_hz > 0:
            self.poll_timer = self.create_timer(1.0 / self.settings.poll_rate_hz, self._poll)
        self.running = True
        self.reader = threading.Thread(target=self._read_loop, name="serial-reader",
                                       daemon=True)
        self.reader.start()
        robots = ", ".join(f"{n}={i}" for n, i in config.robots)
        self.get_logger().info(f"serial bridge on {port.port} at {port.baudrate} baud: "
                               f"{robots}; polling {self.settings.poll_rate_hz} Hz")

    def _read_loop(self) -> None:
        while self.running:
            try:
                data = self.port.read(max(1, self.port.in_waiting))
            except (serial.SerialException, OSError, TypeError) as err:
                if self.running:
                    self.chunks.append(err)  # type: ignore[arg-type]
                    self.wake.trigger()
                return
            if data:
                self.chunks.append(data)
                self.wake.trigger()

    def _drain(self) -> None:
        data = bytearray()
        while self.chunks:
            chunk = self.chunks.popleft()
            if isinstance(chunk, Exception):
                raise RigError(f"serial port {self.port.port!r} failed: {chunk}") from chunk
            data += chunk
        now = self.get_clock().now().nanoseconds
        for reading in self.bridge.receive(bytes(data)):
            if not self.gate.open:
                self.bridge.counts["held_readings"] += 1  # no trial running: robots wait
                continue
            # Readings of one robot in one batch get distinct stamps (the robot pairs by stamp).
            stamp = max(now, self.last_stamp.get(reading.robot, -1) + 1)
            self.last_stamp[reading.robot] = stamp
            self.colour_pubs[reading.robot].publish(
                codec.encode_colour_sensors(reading.counts, stamp, reading.robot))
            self.prox_pubs[reading.robot].publish(
                codec.encode_proximity(reading.ranges, stamp, reading.robot, self.bridge.spec))

    def _on_arena_status(self, msg: DiagnosticArray) -> None:
        state, _ = codec.decode_trial(msg)
        was_open = self.gate.open
        if self.gate.update(state):
            self.get_logger().info(f"the arena's trial is {state or 'gone'}: stopping every "
                                   "robot")
            self.port.write(self.bridge.stop_all(self._time_ms()))
        elif self.gate.open and not was_open:
            self.get_logger().info("the arena's trial runs: readings go to the robots")

    def _on_wheel_cmd(self, robot: str, msg: JointState) -> None:
        if not self.gate.open:
            self.bridge.counts["held_commands"] += 1
            return
        try:
            _, left, right = codec.decode_wheel_cmd(msg)
            frame = self.bridge.command(robot, left, right, self._time_ms())
        except (MessageFormatError, FrameError) as err:
            self.bridge.counts["bad_commands"] += 1
            if robot not in self.warned:
                self.warned.add(robot)
                self.get_logger().warning(f"{robot}: bad wheel_cmd not sent: {err}")
            return
        self.port.write(frame)

    def _poll(self) -> None:
        self.port.write(self.bridge.poll(self._time_ms()))

    def _time_ms(self) -> int:
        return time.time_ns() // 1_000_000

    def _publish_status(self) -> None:
        values = self.bridge.status()
        bad = sum(int(values[k]) for k in ("bad_trailer", "short_frame", "unknown_id"))
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if bad else DiagnosticStatus.OK,
            name=f"colcos serial bridge {self.port.port}",
            message=f"{values['frames']} frames, {bad} malformed or unknown",
            values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    def shutdown(self) -> None:
        """Stop the reader, send zero wheel speeds to every robot, close the port."""
        self.running = False
        try:
            self.port.write(self.bridge.stop_all(self._time_ms()))
            self.port.flush()
        except (serial.SerialException, OSError) as err:
            self.get_logger().error(f"could not send the stop frames: {err}")
        self.port.cancel_read()
        self.reader.join(timeout=1.0)
        self.port.close()


def build_config(args: argparse.Namespace) -> BridgeConfig:
    """Config file (optional) overridden by the command-line flags."""
    data: dict[str, Any] = {}
    if args.config is not None:
        try:
            data = yaml.safe_load(args.config.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as err:
            raise ConfigError(f"config file {str(args.config)!r} cannot be read: {err}") \
                from err
        if not isinstance(data, dict):
            raise ConfigError(f"config file {str(args.config)!r}: expected a mapping of keys")
    if args.port is not None:
        data["port"] = args.port
    if args.baud is not None:
        data["baud"] = args.baud
    if args.poll_rate_hz is not None:
        data["poll_rate_hz"] = args.poll_rate_hz
    if args.status_period_s is not None:
        data["status_period_s"] = args.status_period_s
    if args.no_follow_trial:
        data["follow_trial"] = False
    if args.robot:
        robots = dict(data.get("robots") or {})
        robots.update(parse_assignment(a) for a in args.robot)
        data["robots"] = robots
    config = load_config(data)
    if not config.settings.port:
        raise ConfigError("no serial port: give --port /dev/ttyUSB0 (or port: in --config)")
    return config


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog="colcos-serial-bridge",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="bridge YAML (port, baud, poll_rate_hz, "
                        "status_period_s, proximity, robots: {robot_1: 1, ...})")
    parser.add_argument("--port", help="serial device, e.g. /dev/ttyUSB0")
    parser.add_argument("--baud", type=int, help="baud rate (default 115200)")
    parser.add_argument("--robot", action="append", metavar="robot_N=ID",
                        help="serve robot_N at radio ID (repeat for each robot)")
    parser.add_argument("--poll-rate-hz", type=float,
                        help="DR requests per second and robot (0: robots stream)")
    parser.add_argument("--status-period-s", type=float, help="status message period")
    parser.add_argument("--no-follow-trial", action="store_true",
                        help="pass readings and commands from the start, not only while the "
                        "arena's trial runs (follow_trial: false)")
    args = parser.parse_args(own_args(argv))
    try:
        config = build_config(args)
    except InterfaceError as err:
        print(f"colcos-serial-bridge: {err}", file=sys.stderr)
        return 2
    try:
        port = serial.Serial(config.settings.port, config.settings.baud, timeout=0.2,
                             write_timeout=1.0)
    except (serial.SerialException, ValueError) as err:
        print(f"colcos-serial-bridge: cannot open serial port {config.settings.port!r}: {err}",
              file=sys.stderr)
        return 1
    return spin_node("colcos-serial-bridge", lambda: SerialBridgeNode(config, port), argv,
                     fatal=(RigError,), fatal_code=1, close=lambda node: node.shutdown(),
                     no_node=port.close)


if __name__ == "__main__":
    sys.exit(main())
