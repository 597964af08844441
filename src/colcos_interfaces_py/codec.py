"""Conversions between colcos messages and numpy arrays, with validation of what arrives.

Decoders raise :class:`MessageFormatError` naming what was wrong; they never return a
half-valid reading. Encoders build messages the way the contract in docs/interfaces.md says.
"""

from __future__ import annotations

import math
from array import array

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image, JointState, LaserScan

from colcos_interfaces_py import names
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.spec import ADC_MAX, SENSOR_COUNT, RobotSpec

_NS = 1_000_000_000
COLOUR_ENCODING = "rgba16"
IMAGE_ENCODING = "rgb8"


def time_msg(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of an integer nanosecond stamp."""
    return Time(sec=stamp_ns // _NS, nanosec=stamp_ns % _NS)


def stamp_ns(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def encode_colour_sensors(counts: np.ndarray, stamp: int, robot: str) -> Image:
    """Image (1 x 4, rgba16) of the four sensors' raw R, G, B, clear counts, shape (4, 4)."""
    counts = np.asarray(counts)
    if counts.shape != (SENSOR_COUNT, 4):
        raise ValueError(f"colour counts shape {counts.shape} must be ({SENSOR_COUNT}, 4)")
    data = np.ascontiguousarray(counts, dtype="<u2").tobytes()
    msg = Image(height=1, width=SENSOR_COUNT, encoding=COLOUR_ENCODING, is_bigendian=0,
                step=SENSOR_COUNT * 8)
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = names.base_link(robot)
    msg.data = array("B", data)
    return msg


def decode_colour_sensors(msg: Image) -> np.ndarray:
    """Raw counts (4 sensors x R, G, B, clear) as uint16 from a colour_sensors Image."""
    kind = "colour_sensors"
    if msg.encoding != COLOUR_ENCODING:
        raise MessageFormatError(kind, f"encoding {msg.encoding!r}, expected {COLOUR_ENCODING!r}")
    if (msg.height, msg.width) != (1, SENSOR_COUNT):
        raise MessageFormatError(
            kind, f"size {msg.height}x{msg.width}, expected 1x{SENSOR_COUNT}")
    expected = SENSOR_COUNT * 8
    if msg.step != expected or len(msg.data) != expected:
        raise MessageFormatError(
            kind, f"step {msg.step} and {len(msg.data)} data bytes, expected {expected} each")
    dtype = ">u2" if msg.is_bigendian else "<u2"
    return np.frombuffer(bytes(msg.data), dtype=dtype).reshape(SENSOR_COUNT, 4).astype(np.uint16)


def encode_proximity(ranges: np.ndarray, stamp: int, robot: str, spec: RobotSpec) -> LaserScan:
    """LaserScan of the front proximity beams (surface-to-surface metres, +inf = nothing)."""
    angles = spec.proximity_angles_rad
    ranges = np.asarray(ranges, dtype=np.float64)
    if ranges.shape != (len(angles),):
        raise ValueError(f"proximity ranges shape {ranges.shape} must be ({len(angles)},)")
    msg = LaserScan(
        angle_min=float(angles[0]),
        angle_max=float(angles[-1]),
        angle_increment=float(angles[1] - angles[0]) if len(angles) > 1 else 0.0,
        range_min=0.0,
        range_max=float(spec.proximity_range_m),
        ranges=array("f", ranges.astype(np.float32).tobytes()),
    )
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = names.base_link(robot)
    return msg


def decode_proximity(msg: LaserScan) -> tuple[np.ndarray, np.ndarray]:
    """(beam angles in the robot frame, ranges) of a proximity LaserScan; +inf = no return."""
    kind = "proximity"
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    if ranges.size == 0:
        raise MessageFormatError(kind, "no ranges, expected at least one beam")
    for field in ("angle_min", "angle_max", "angle_increment"):
        if not math.isfinite(getattr(msg, field)):
            raise MessageFormatError(kind, f"{field} {getattr(msg, field)!r} is not finite")
    if np.isnan(ranges).any() or (ranges < 0).any():
        raise MessageFormatError(kind, f"ranges {ranges.tolist()} must be >= 0 or +inf")
    angles = msg.angle_min + msg.angle_increment * np.arange(ranges.size)
    return angles, ranges


def encode_wheel_cmd(stamp: int, left_rad_s: float, right_rad_s: float) -> JointState:
    """JointState with the wheels' angular velocities (rad/s), stamped with the reading's time."""
    msg = JointState(name=list(names.WHEEL_JOINTS),
                     velocity=[float(left_rad_s), float(right_rad_s)])
    msg.header.stamp = time_msg(stamp)
    return msg


def decode_wheel_cmd(msg: JointState) -> tuple[int, float, float]:
    """(stamp ns, left, right) of a wheel command (rad/s); values must be finite.

    Speeds beyond the robot's limit are valid commands: the motors saturate
    (``RobotSpec.saturate``, applied where the wheels turn).
    """
    kind = "wheel_cmd"
    if sorted(msg.name) != sorted(names.WHEEL_JOINTS) or len(msg.velocity) != 2:
        raise MessageFormatError(
            kind, f"names {list(msg.name)} with {len(msg.velocity)} velocities, "
                  f"expected {list(names.WHEEL_JOINTS)} with 2")
    speeds = dict(zip(msg.name, msg.velocity))
    left, right = speeds[names.LEFT_WHEEL], speeds[names.RIGHT_WHEEL]
    for joint, value in ((names.LEFT_WHEEL, left), (names.RIGHT_WHEEL, right)):
        if not math.isfinite(value):
            raise MessageFormatError(kind, f"{joint} velocity {value!r} rad/s, expected finite")
    return stamp_ns(msg.header.stamp), float(left), float(right)


def encode_pose(x: float, y: float, heading: float, stamp: int) -> PoseStamped:
    """PoseStamped in the arena frame; heading as a rotation about z."""
    msg = PoseStamped()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = names.ARENA_FRAME
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    msg.pose.orientation.z = math.sin(heading / 2.0)
    msg.pose.orientation.w = math.cos(heading / 2.0)
    return msg


def decode_pose(msg: PoseStamped) -> tuple[float, float, float]:
    """(x, y, heading) of a PoseStamped in the arena frame."""
    q = msg.pose.orientation
    heading = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return msg.pose.position.x, msg.pose.position.y, heading


def decode_status(msg: DiagnosticArray) -> dict[str, str]:
    """The key-values of a status topic's first status (``/arena/status``; empty when the
    array holds none)."""
    return {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}


def decode_trial(msg: DiagnosticArray) -> tuple[str, float]:
    """(state, sim time s) of an ``/arena/status`` array: ``names.STATE_WAITING``,
    ``STATE_RUNNING`` or ``STATE_FINISHED`` ("" when it names none) and the trial's time
    (0.0 when absent or not a finite number >= 0)."""
    values = decode_status(msg)
    try:
        time_s = float(values.get(names.STATUS_SIM_TIME, "0"))
    except ValueError:
        time_s = 0.0
    if not (math.isfinite(time_s) and time_s >= 0.0):
        time_s = 0.0
    return values.get(names.STATUS_STATE, ""), time_s


def encode_rgb_image(pixels: np.ndarray, stamp: int) -> Image:
    """rgb8 Image of an (H, W, 3) uint8 array; data assigned as array('B') (fast path)."""
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] != 3:
        raise ValueError(f"image array {pixels.shape} {pixels.dtype} must be (H, W, 3) uint8")
    height, width, _ = pixels.shape
    msg = Image(height=height, width=width, encoding=IMAGE_ENCODING, is_bigendian=0,
                step=width * 3)
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = names.ARENA_FRAME
    data = array("B")
    data.frombytes(np.ascontiguousarray(pixels).data)  # one copy of the 6 MB, not two
    msg.data = data
    return msg


def decode_rgb_image(msg: Image) -> np.ndarray:
    """(H, W, 3) uint8 view of an rgb8 Image."""
    if msg.encoding != IMAGE_ENCODING or msg.step != msg.width * 3:
        raise MessageFormatError(
            "pheromone_image", f"encoding {msg.encoding!r} step {msg.step}, expected "
                               f"{IMAGE_ENCODING!r} with step {msg.width * 3}")
    if len(msg.data) != msg.height * msg.step:
        raise MessageFormatError(
            "pheromone_image", f"{len(msg.data)} data bytes, expected height {msg.height} x "
                               f"step {msg.step} = {msg.height * msg.step}")
    return np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)


__all__ = [
    "ADC_MAX",
    "decode_colour_sensors",
    "decode_pose",
    "decode_status",
    "decode_trial",
    "decode_proximity",
    "decode_rgb_image",
    "decode_wheel_cmd",
    "encode_colour_sensors",
    "encode_pose",
    "encode_proximity",
    "encode_rgb_image",
    "encode_wheel_cmd",
    "stamp_ns",
    "time_msg",
]
