"""The radio bridge's logic: telemetry bytes -> contract readings, wheel commands -> frames.

One bridge serves one serial port and any number of robot IDs. Plain Python (no rclpy): the
node ``colcos_rig.serial_node`` only moves bytes and messages.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from colcos_interfaces_py import names
from colcos_interfaces_py.settings import from_mapping, setting
from colcos_interfaces_py.spec import ADC_MAX, DEFAULT_SPEC, RobotSpec
from colcos_rig import frames
from colcos_rig.errors import ConfigError, FrameError



@dataclass(frozen=True, kw_only=True)
class ProximityModel:
    """Reflected IR counts -> distance, inverse-square: d = ref_m * sqrt(ref_counts / s).

    No public firmware or datasheet defines the robot's IR units: measure ``ref_counts``
    with an obstacle at ``ref_m`` for each robot type (docs/rig.md).
    """

    ref_counts: float = setting(1000.0, "reflected IR counts (emitter on - off) with an "
                                "obstacle at ref_m", lo=0.0, lo_open=True, hi=1e9,
                                source="chosen: placeholder until measured on a robot")
    ref_m: float = setting(0.02, "obstacle distance (m) at which ref_counts was measured",
                           lo=0.0, lo_open=True, hi=1.0, source="chosen")

    def ranges(self, signal: np.ndarray, spec: RobotSpec) -> np.ndarray:
        """Distances (m) of reflected-IR signals; +inf for no signal or beyond range_max."""
        signal = np.asarray(signal, dtype=np.float64)
        with np.errstate(divide="ignore"):
            d = self.ref_m * np.sqrt(self.ref_counts / signal)
        return np.where((signal > 0) & (d <= spec.proximity_range_m), d, math.inf)


@dataclass(frozen=True, kw_only=True)
class ColourCalibration:
    """A robot's raw colour counts -> the contract's counts (``RobotSpec.counts_per_level``
    per screen level), per channel R, G, B: ``(raw - dark) * counts_per_level / gain``,
    rounded and clipped to 0 .. 65535. The defaults leave the counts as they arrive."""

    gain: tuple[float, float, float] | None = setting(
        None, "the robot's raw counts per screen level, R, G, B (measured on a white "
        "screen); null: counts_per_level (no scaling)", lo=0.0, lo_open=True, hi=65535.0,
        source="chosen: placeholder until measured on a robot")
    dark: tuple[float, float, float] = setting((0.0, 0.0, 0.0), "the robot's raw counts at "
                                               "screen level 0 (black), R, G, B", lo=0.0,
                                               hi=65535.0, source="chosen")

    @property
    def identity(self) -> bool:
        """True when the counts pass unchanged (no gain given, no dark offset)."""
        return self.gain is None and not any(self.dark)

    def contract_counts(self, raw: NDArray[np.int64], spec: RobotSpec) -> NDArray[np.int64]:
        """Contract counts of raw counts ``[..., 3]`` (R, G, B)."""
        if self.identity:
            return np.asarray(raw, dtype=np.int64)
        gain = np.array(self.gain if self.gain is not None else (spec.counts_per_level,) * 3)
        mapped = np.rint((np.asarray(raw, dtype=np.float64) - np.array(self.dark))
                         * spec.counts_per_level / gain)
        counts: NDArray[np.int64] = np.clip(mapped, 0, ADC_MAX).astype(np.int64)
        return counts


@dataclass(frozen=True, kw_only=True)
class BridgeSettings:
    """Serial link and polling of one bridge (the YAML keys besides ``robots``)."""

    port: str = setting("", "serial device of the radio dongle, e.g. /dev/ttyUSB0")
    baud: int = setting(115200, "baud rate (8N1)", lo=1, hi=10_000_000,
                        source="rig software: 115200")
    poll_rate_hz: float = setting(5.0, "telemetry requests (DR, 1 packet) per second and "
                                  "robot; 0: the robots stream by themselves", lo=0.0,
                                  hi=1000.0, source="chosen: the control rate")
    status_period_s: float = setting(1.0, "period of the bridge's status message", lo=0.01,
                                     hi=3600.0)
    follow_trial: bool = setting(True, "pass readings to the robots and their wheel "
                                 "commands to the radio only while the arena's trial runs "
                                 "(/arena/status), and stop every robot when it ends; false: "
                                 "from the first telemetry on (robots without an arena)",
                                 source="chosen: robots move only during the trial, as in "
                                 "simulation")
    proximity: ProximityModel = setting(ProximityModel(), "IR -> distance model")
    colour: ColourCalibration = setting(ColourCalibration(), "raw colour counts -> the "
                                        "contract's counts")


@dataclass(frozen=True, kw_only=True)
class BridgeConfig:
    """Settings plus the robots this port serves: (name, radio ID) pairs."""

    settings: BridgeSettings = field(default_factory=BridgeSettings)
    robots: tuple[tuple[str, int], ...] = ()

    def __post_init__(self) -> None:
        if not self.robots:
            raise ConfigError("bridge serves no robots: give robots: {robot_1: 1, ...} or "
                              "--robot robot_1=1")
        seen_names: set[str] = set()
        seen_ids: set[int] = set()
        for name, rid in self.robots:
            try:
                names.robot_index(name)
            except ValueError as err:
                raise ConfigError(f"bridge robots: {err}") from err
            if isinstance(rid, bool) or not isinstance(rid, int) or not 0 <= rid <= 255 \
                    or rid == frames.BROADCAST_ID:
                raise ConfigError(f"bridge robots.{name} = {rid!r}: expected a radio ID "
                                  f"0 .. 255 other than {frames.BROADCAST_ID} (broadcast)")
            if name in seen_names or rid in seen_ids:
                raise ConfigError(f"bridge robots: {name}={rid} repeats a name or an ID")
            seen_names.add(name)
            seen_ids.add(rid)


def parse_assignment(text: str) -> tuple[str, int]:
    """``robot_3=17`` -> ("robot_3", 17)."""
    name, sep, rid = text.strip().partition("=")
    if not (sep and names.is_robot(name) and rid.isascii() and rid.isdigit()):
        raise ConfigError(f"robot assignment {text!r}: expected robot_<n>=<radio id>, "
                          "e.g. robot_1=7")
    return name, int(rid)


def load_config(data: Any, where: str = "bridge") -> BridgeConfig:
    """BridgeConfig of a YAML mapping (settings keys plus ``robots: {name: id}``)."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} = {data!r}: expected a mapping of keys")
    data = dict(data)
    robots = data.pop("robots", None) or {}
    if not isinstance(robots, Mapping):
        raise ConfigError(f"{where}.robots = {robots!r}: expected a mapping robot_<n>: id")
    return BridgeConfig(settings=from_mapping(BridgeSettings, data, where),
                        robots=tuple((str(k), v) for k, v in robots.items()))


@dataclass(frozen=True)
class Reading:
    """One robot's telemetry in contract form."""

    robot: str
    counts: np.ndarray  # (4, 4) uint16, contract sensor order, R, G, B, clear
    ranges: np.ndarray  # (3,) m at the spec's beam angles (-40, 0, +40 deg), +inf = nothing
    telemetry: frames.Telemetry


class TrialGate:
    """Whether readings and wheel commands pass between robots and radio: always, or
    (``follow``) only while the arena's trial runs, from its status's state."""

    def __init__(self, follow: bool) -> None:
        self.follow = follow
        self.state = ""  # the arena's last state ("" before any status)

    @property
    def open(self) -> bool:
        return not self.follow or self.state == names.STATE_RUNNING

    def update(self, state: str) -> bool:
        """Take the arena's latest state; True when a running trial has just ended (the
        robots are to be stopped)."""
        ended = (self.follow and self.state == names.STATE_RUNNING
                 and state != names.STATE_RUNNING)
        self.state = state
        return ended


class Bridge:
    """Telemetry decoding and command encoding for the robots of one port."""

    def __init__(self, config: BridgeConfig, spec: RobotSpec = DEFAULT_SPEC) -> None:
        if len(spec.proximity_angles_rad) != 3:
            raise ConfigError(f"the robot has 3 front IR sensors; the spec has "
                              f"{len(spec.proximity_angles_rad)} proximity beams")
        self.config = config
        self.spec = spec
        self.ids = dict(config.robots)
        self.robots = {rid: name for name, rid in config.robots}
        self.parser = frames.FrameParser(frames.TELEMETRY_FRAME_LEN)
        self.counts: Counter[str] = Counter()
        self.unknown_ids: Counter[int] = Counter()
        self.last: dict[str, frames.Telemetry] = {}

    def receive(self, data: bytes) -> list[Reading]:
        """Readings of the good frames in ``data`` from known robots, in arrival order."""
        readings = []
        for payload in self.parser.feed(data):
            telemetry = frames.decode_telemetry(payload)
            name = self.robots.get(telemetry.robot_id)
            if name is None:
                self.counts["unknown_id"] += 1
                self.unknown_ids[telemetry.robot_id] += 1
                continue
            self.counts[f"telemetry {name}"] += 1
            self.last[name] = telemetry
            # Beams at -40, 0, +40 deg are the right, middle and left IR sensors.
            signal = telemetry.ir_signal()[::-1]
            readings.append(Reading(name, self._counts(telemetry),
                                    self.config.settings.proximity.ranges(signal, self.spec),
                                    telemetry))
        return readings

    def _counts(self, telemetry: frames.Telemetry) -> np.ndarray:
        """Contract colour counts ``(4, 4)`` of a telemetry's raw ones, calibrated."""
        calibration = self.config.settings.colour
        if calibration.identity:
            return telemetry.sensor_counts()
        rgb = calibration.contract_counts(np.array(telemetry.colour, dtype=np.int64), self.spec)
        calibrated = dataclasses.replace(telemetry, colour=tuple(
            (int(r), int(g), int(b)) for r, g, b in rgb))
        return calibrated.sensor_counts()

    def command(self, robot: str, left_rad_s: float, right_rad_s: float,
                time_ms: int) -> bytes:
        """The ``MWS`` frame of one robot's wheel command (rad/s; beyond the spec's max, at
        the max: ``RobotSpec.saturate``)."""
        rid = self.ids.get(robot)
        if rid is None:
            raise FrameError(f"robot {robot!r} is not served by this bridge "
                             f"({', '.join(self.ids)})")
        for side, value in (("left", left_rad_s), ("right", right_rad_s)):
            if not math.isfinite(value):
                raise FrameError(f"{robot} {side} wheel speed {value!r} rad/s: expected finite")
        left, right = self.spec.saturate(np.array([left_rad_s, right_rad_s])).tolist()
        self.counts["commands"] += 1
        return frames.wheel_speeds(rid, time_ms, left, right)

    def poll(self, time_ms: int) -> bytes:
        """One ``DR`` (1 packet) frame per robot, in ID order."""
        return b"".join(frames.request_telemetry(rid, time_ms, 1) for rid in sorted(self.robots))

    def stop_all(self, time_ms: int) -> bytes:
        """Zero wheel speeds to every robot (sent when the bridge stops)."""
        return b"".join(frames.wheel_speeds(rid, time_ms, 0.0, 0.0) for rid in sorted(self.robots))

    def status(self) -> dict[str, str]:
        """Counters for the status message: frames, malformed kinds, unknown IDs, commands."""
        values = {k: str(self.parser.counts[k]) for k in
                  ("frames", "bad_trailer", "short_frame", "skipped_bytes")}
        values["unknown_id"] = str(self.counts["unknown_id"])
        if self.unknown_ids:
            values["unknown_ids"] = " ".join(str(i) for i in sorted(self.unknown_ids))
        values["commands"] = str(self.counts["commands"])
        values["bad_commands"] = str(self.counts["bad_commands"])
        values["held_readings"] = str(self.counts["held_readings"])  # no trial running
        values["held_commands"] = str(self.counts["held_commands"])
        for name in self.ids:
            values[f"telemetry {name}"] = str(self.counts[f"telemetry {name}"])
            if name in self.last:
                values[f"battery {name}"] = str(self.last[name].battery_voltage)
        return values
