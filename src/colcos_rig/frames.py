"""The ColCOSPhi radio frame format: telemetry (robot -> PC) and commands (PC -> robot).

Every frame is ``01 FE`` + payload + ``FE 01``, with no checksum and no byte stuffing
(facts in docs/rig.md, read from the rig's public PC software). Telemetry payloads are 96
bytes, command payloads 32 bytes (zero-padded). ``MWS`` (wheel speeds) is this project's
own opcode and needs firmware that implements it; the other opcodes are the rig's.
"""

from __future__ import annotations

import enum
import math
import struct
from collections import Counter
from dataclasses import dataclass

import numpy as np

from colcos_interfaces_py.spec import ADC_MAX, SENSOR_COUNT
from colcos_rig.errors import FrameError

HEADER = b"\x01\xfe"
TRAILER = b"\xfe\x01"
BROADCAST_ID = 200

# <B I B B 3h 6H 2H 12H 9f 7B: id, time, battery V, I, yaw/pitch/roll, IR on x3, IR off x3,
# proximity x2, colour front/back/left/right x (R, G, B), 9 firmware floats, 7 reserved.
TELEMETRY = struct.Struct("<BIBB3h6H2H12H9f7B")
TELEMETRY_FRAME_LEN = len(HEADER) + TELEMETRY.size + len(TRAILER)  # 100
COMMAND_PAYLOAD_LEN = 32
COMMAND_FRAME_LEN = len(HEADER) + COMMAND_PAYLOAD_LEN + len(TRAILER)  # 36
_COMMAND_HEAD = struct.Struct("<BI")

# Wire order of the colour sensors, and where each goes in the contract's order
# (sensor j at Y+, X+, Y-, X- = left, front, right, back; docs/interfaces.md).
WIRE_COLOUR_ORDER = ("front", "back", "left", "right")
CONTRACT_FROM_WIRE = (2, 0, 3, 1)  # contract sensor j reads wire sensor CONTRACT_FROM_WIRE[j]


class Opcode(enum.Enum):
    """ASCII opcodes of command frames."""

    FORWARD = b"MFD"
    BACK = b"MBK"
    LEFT = b"MML"
    RIGHT = b"MMR"
    START = b"MST"
    STOP = b"MSP"
    WRITE_PARAMS = b"DWP"
    REQUEST_TELEMETRY = b"DR"
    WRITE_DATA = b"DWD"
    WHEEL_SPEEDS = b"MWS"  # this project's: two f32, left and right wheel in rad/s


@dataclass(frozen=True, kw_only=True)
class Telemetry:
    """One decoded telemetry payload; every value raw, as the robot sent it."""

    robot_id: int
    system_time: int = 0
    battery_voltage: int = 0
    battery_current: int = 0
    attitude: tuple[int, int, int] = (0, 0, 0)  # yaw, pitch, roll
    ir_on: tuple[int, int, int] = (0, 0, 0)  # left, middle, right, emitter on
    ir_off: tuple[int, int, int] = (0, 0, 0)  # the same, emitter off (ambient)
    proximity: tuple[int, int] = (0, 0)  # left, right
    colour: tuple[tuple[int, int, int], ...] = ((0, 0, 0),) * 4  # front, back, left, right
    floats: tuple[float, ...] = (0.0,) * 9
    reserved: tuple[int, ...] = (0,) * 7

    def sensor_counts(self) -> np.ndarray:
        """Contract colour counts ``(4, 4)`` uint16: sensors Y+, X+, Y-, X-; R, G, B, clear.

        The robot sends no clear channel; clear = R + G + B saturating at 65535, as the
        simulated sensor reports it.
        """
        rgb = np.array([self.colour[w] for w in CONTRACT_FROM_WIRE], dtype=np.int64)
        clear = np.minimum(rgb.sum(axis=1), ADC_MAX)
        return np.concatenate([rgb, clear[:, None]], axis=1).astype(np.uint16)

    def ir_signal(self) -> np.ndarray:
        """Reflected IR per front sensor (emitter on minus ambient, >= 0): left, middle, right."""
        return np.maximum(np.array(self.ir_on, dtype=np.float64)
                          - np.array(self.ir_off, dtype=np.float64), 0.0)


def frame(payload: bytes) -> bytes:
    """``payload`` between the header and the trailer."""
    return HEADER + payload + TRAILER


def encode_telemetry(t: Telemetry) -> bytes:
    """The 100-byte wire frame of a telemetry record (what a robot sends)."""
    if len(t.colour) != SENSOR_COUNT or any(len(c) != 3 for c in t.colour):
        raise FrameError(f"telemetry colour {t.colour!r}: expected 4 sensors x (R, G, B)")
    if len(t.floats) != 9 or len(t.reserved) != 7:
        raise FrameError(f"telemetry has {len(t.floats)} floats and {len(t.reserved)} "
                         "reserved bytes, expected 9 and 7")
    values = (t.robot_id, t.system_time, t.battery_voltage, t.battery_current, *t.attitude,
              *t.ir_on, *t.ir_off, *t.proximity, *(v for c in t.colour for v in c),
              *t.floats, *t.reserved)
    try:
        return frame(TELEMETRY.pack(*values))
    except struct.error as err:
        raise FrameError(f"telemetry {t!r} does not fit the frame: {err}") from err


def decode_telemetry(payload: bytes) -> Telemetry:
    """Telemetry record of a 96-byte payload (the bytes between header and trailer)."""
    if len(payload) != TELEMETRY.size:
        raise FrameError(f"telemetry payload of {len(payload)} bytes, expected "
                         f"{TELEMETRY.size}")
    v = TELEMETRY.unpack(payload)
    colour = tuple(tuple(v[15 + 3 * s:18 + 3 * s]) for s in range(4))
    return Telemetry(robot_id=v[0], system_time=v[1], battery_voltage=v[2],
                     battery_current=v[3], attitude=tuple(v[4:7]), ir_on=tuple(v[7:10]),
                     ir_off=tuple(v[10:13]), proximity=tuple(v[13:15]),
                     colour=colour, floats=tuple(v[27:36]), reserved=tuple(v[36:43]))


def _check_id(robot_id: int, *, broadcast_ok: bool) -> None:
    if isinstance(robot_id, bool) or not isinstance(robot_id, int) or not 0 <= robot_id <= 255:
        raise FrameError(f"robot ID {robot_id!r}: expected an integer 0 .. 255")
    if robot_id == BROADCAST_ID and not broadcast_ok:
        raise FrameError(f"robot ID {robot_id} is the broadcast address (all robots)")


def encode_command(robot_id: int, time_ms: int, opcode: Opcode, args: bytes = b"") -> bytes:
    """A 36-byte command frame: ID, PC time in ms (u32, wraps), opcode, arguments, zeros."""
    _check_id(robot_id, broadcast_ok=True)
    payload = _COMMAND_HEAD.pack(robot_id, time_ms & 0xFFFFFFFF) + opcode.value + args
    if len(payload) > COMMAND_PAYLOAD_LEN:
        raise FrameError(f"command {opcode.value.decode()} with {len(args)} argument bytes is "
                         f"{len(payload)} bytes, expected at most {COMMAND_PAYLOAD_LEN}")
    return frame(payload.ljust(COMMAND_PAYLOAD_LEN, b"\x00"))


def wheel_speeds(robot_id: int, time_ms: int, left_rad_s: float, right_rad_s: float) -> bytes:
    """``MWS`` frame: left and right wheel angular velocity in rad/s, f32 little-endian."""
    for side, value in (("left", left_rad_s), ("right", right_rad_s)):
        if not math.isfinite(value):
            raise FrameError(f"{side} wheel speed {value!r} rad/s: expected a finite number")
    return encode_command(robot_id, time_ms, Opcode.WHEEL_SPEEDS,
                          struct.pack("<2f", left_rad_s, right_rad_s))


def request_telemetry(robot_id: int, time_ms: int, count: int = 1) -> bytes:
    """``DR`` frame: ask a robot (or all, ID 200) for ``count`` telemetry packets."""
    if not 1 <= count <= 255:
        raise FrameError(f"telemetry request count {count!r}: expected 1 .. 255")
    return encode_command(robot_id, time_ms, Opcode.REQUEST_TELEMETRY, bytes([count]))


@dataclass(frozen=True)
class Command:
    """A decoded command frame (what a robot's firmware sees)."""

    robot_id: int
    time_ms: int
    opcode: Opcode
    args: bytes  # everything after the opcode, padding included

    def floats(self, n: int) -> tuple[float, ...]:
        """The first ``n`` f32 arguments."""
        return struct.unpack_from(f"<{n}f", self.args)


_BY_LENGTH = sorted(Opcode, key=lambda op: -len(op.value))


def decode_command(data: bytes) -> Command:
    """Command of a 36-byte frame (header and trailer included)."""
    if len(data) != COMMAND_FRAME_LEN:
        raise FrameError(f"command frame of {len(data)} bytes, expected {COMMAND_FRAME_LEN}")
    if data[:2] != HEADER or data[-2:] != TRAILER:
        raise FrameError(f"command frame framing {data[:2].hex()}..{data[-2:].hex()}, "
                         f"expected {HEADER.hex()}..{TRAILER.hex()}")
    payload = data[2:-2]
    robot_id, time_ms = _COMMAND_HEAD.unpack_from(payload)
    rest = payload[_COMMAND_HEAD.size:]
    for op in _BY_LENGTH:
        if rest.startswith(op.value):
            return Command(robot_id, time_ms, op, rest[len(op.value):])
    raise FrameError(f"command opcode bytes {rest[:3]!r}: expected one of "
                     f"{', '.join(op.value.decode() for op in Opcode)}")


class FrameParser:
    """Splits a byte stream into fixed-length frames; malformed ones are counted and skipped.

    Counters: ``frames`` (good), ``bad_trailer`` (the bytes where the trailer belongs are
    not ``FE 01``), ``short_frame`` (a trailer and the next header come before the full
    length), ``skipped_bytes`` (bytes outside any frame).
    """

    def __init__(self, frame_len: int = TELEMETRY_FRAME_LEN) -> None:
        if frame_len < len(HEADER) + len(TRAILER):
            raise FrameError(f"frame length {frame_len} is shorter than header + trailer")
        self.frame_len = frame_len
        self.buffer = bytearray()
        self.counts: Counter[str] = Counter()

    def feed(self, data: bytes) -> list[bytes]:
        """Payloads of the complete good frames in ``data`` (with what was buffered)."""
        self.buffer += data
        payloads: list[bytes] = []
        while True:
            start = self.buffer.find(HEADER)
            if start < 0:
                # Keep a last 0x01: it may be the first byte of the next header.
                keep = 1 if self.buffer[-1:] == HEADER[:1] else 0
                self.counts["skipped_bytes"] += len(self.buffer) - keep
                del self.buffer[:len(self.buffer) - keep]
                return payloads
            if start:
                self.counts["skipped_bytes"] += start
                del self.buffer[:start]
            if len(self.buffer) < self.frame_len:
                return payloads
            end = self.frame_len - len(TRAILER)
            if self.buffer[end:self.frame_len] == TRAILER:
                payloads.append(bytes(self.buffer[len(HEADER):end]))
                self.counts["frames"] += 1
                del self.buffer[:self.frame_len]
                continue
            cut = self.buffer.find(TRAILER + HEADER, len(HEADER), self.frame_len)
            if cut >= 0:
                self.counts["short_frame"] += 1
                del self.buffer[:cut + len(TRAILER)]
            else:
                self.counts["bad_trailer"] += 1
                del self.buffer[:1]
