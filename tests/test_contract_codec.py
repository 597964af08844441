"""Message codecs: round trips and the rejection of malformed messages, with their reasons."""

from __future__ import annotations

import math
from array import array

import numpy as np
import pytest
from sensor_msgs.msg import Image, JointState

from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import InterfaceError, MessageFormatError
from colcos_interfaces_py.spec import ADC_MAX, DEFAULT_SPEC

SPEC = DEFAULT_SPEC


def _raises(fn: object, *args: object) -> MessageFormatError:
    with pytest.raises(MessageFormatError) as info:
        fn(*args)  # type: ignore[operator]
    assert isinstance(info.value, InterfaceError)
    return info.value


def test_time_round_trip() -> None:
    t = codec.time_msg(1_234_567_890_123)
    assert (t.sec, t.nanosec) == (1234, 567_890_123)
    assert codec.stamp_ns(t) == 1_234_567_890_123
    assert codec.stamp_ns(codec.time_msg(0)) == 0


# --- colour sensors -------------------------------------------------------------------------


def test_colour_sensors_round_trip() -> None:
    rng = np.random.default_rng(0)
    counts = rng.integers(0, ADC_MAX + 1, (4, 4)).astype(np.uint16)
    counts[0, 0], counts[3, 3] = 0, ADC_MAX
    msg = codec.encode_colour_sensors(counts, 2_500_000_001, "robot_3")
    assert (msg.height, msg.width, msg.encoding, msg.step) == (1, 4, "rgba16", 32)
    assert msg.is_bigendian == 0 and len(msg.data) == 32
    assert msg.header.frame_id == "robot_3/base_link"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (2, 500_000_001)
    back = codec.decode_colour_sensors(msg)
    assert back.dtype == np.uint16
    np.testing.assert_array_equal(back, counts)
    # Sensor j is pixel j; channels R, G, B, clear, little-endian 16 bit.
    assert bytes(msg.data[8:10]) == int(counts[1, 0]).to_bytes(2, "little")


def test_colour_sensors_big_endian_is_read() -> None:
    counts = np.arange(16, dtype=np.uint16).reshape(4, 4) * 1000
    msg = Image(height=1, width=4, encoding="rgba16", is_bigendian=1, step=32,
                data=array("B", counts.astype(">u2").tobytes()))
    np.testing.assert_array_equal(codec.decode_colour_sensors(msg), counts)


def test_colour_sensors_wrong_encoding() -> None:
    msg = codec.encode_colour_sensors(np.zeros((4, 4)), 0, "robot_1")
    msg.encoding = "rgb8"
    err = _raises(codec.decode_colour_sensors, msg)
    assert str(err) == "colour_sensors: encoding 'rgb8', expected 'rgba16'"
    assert err.kind == "colour_sensors"


def test_colour_sensors_wrong_size() -> None:
    msg = codec.encode_colour_sensors(np.zeros((4, 4)), 0, "robot_1")
    msg.height, msg.width = 2, 2
    assert str(_raises(codec.decode_colour_sensors, msg)) == (
        "colour_sensors: size 2x2, expected 1x4")
    msg = codec.encode_colour_sensors(np.zeros((4, 4)), 0, "robot_1")
    msg.data = msg.data[:30]
    assert str(_raises(codec.decode_colour_sensors, msg)) == (
        "colour_sensors: step 32 and 30 data bytes, expected 32 each")
    msg = codec.encode_colour_sensors(np.zeros((4, 4)), 0, "robot_1")
    msg.step = 24
    assert str(_raises(codec.decode_colour_sensors, msg)) == (
        "colour_sensors: step 24 and 32 data bytes, expected 32 each")


def test_colour_sensors_encoder_checks_the_shape() -> None:
    with pytest.raises(ValueError, match=r"colour counts shape \(4, 3\) must be \(4, 4\)"):
        codec.encode_colour_sensors(np.zeros((4, 3)), 0, "robot_1")


# --- proximity ------------------------------------------------------------------------------


def test_proximity_round_trip() -> None:
    ranges = np.array([0.01, math.inf, 0.049])
    msg = codec.encode_proximity(ranges, 7, "robot_2", SPEC)
    assert msg.header.frame_id == "robot_2/base_link"
    assert msg.range_max == pytest.approx(0.05, rel=1e-7)
    angles, back = codec.decode_proximity(msg)
    np.testing.assert_allclose(angles, SPEC.proximity_angles_rad, atol=1e-6)
    np.testing.assert_array_equal(back, ranges.astype(np.float32).astype(np.float64))
    assert back[1] == math.inf


def test_proximity_encoder_checks_the_shape() -> None:
    with pytest.raises(ValueError, match=r"proximity ranges shape \(2,\) must be \(3,\)"):
        codec.encode_proximity(np.zeros(2), 0, "robot_1", SPEC)


def test_proximity_nan_or_negative_range() -> None:
    msg = codec.encode_proximity(np.array([0.01, 0.02, 0.03]), 0, "robot_1", SPEC)
    msg.ranges = array("f", [0.01, math.nan, 0.03])
    err = _raises(codec.decode_proximity, msg)
    assert str(err).startswith("proximity: ranges [0.0099")
    assert "nan" in str(err) and str(err).endswith("must be >= 0 or +inf")
    msg.ranges = array("f", [0.01, -0.5, 0.03])
    assert "-0.5" in str(_raises(codec.decode_proximity, msg))


def test_proximity_no_ranges_or_bad_angles() -> None:
    msg = codec.encode_proximity(np.array([0.01, 0.02, 0.03]), 0, "robot_1", SPEC)
    msg.ranges = array("f", [])
    assert str(_raises(codec.decode_proximity, msg)) == (
        "proximity: no ranges, expected at least one beam")
    msg = codec.encode_proximity(np.array([0.01, 0.02, 0.03]), 0, "robot_1", SPEC)
    msg.angle_increment = math.inf
    assert str(_raises(codec.decode_proximity, msg)) == (
        "proximity: angle_increment inf is not finite")


# --- wheel commands -------------------------------------------------------------------------


def test_wheel_cmd_round_trip() -> None:
    msg = codec.encode_wheel_cmd(3_000_000_007, 1.5, -2.25)
    assert list(msg.name) == ["left_wheel", "right_wheel"]
    assert codec.decode_wheel_cmd(msg) == (3_000_000_007, 1.5, -2.25)
    assert codec.decode_wheel_cmd(codec.encode_wheel_cmd(0, 10.5, -1e308)) == (
        0, 10.5, -1e308)  # beyond the limit: valid, the motors saturate


def test_wheel_cmd_joints_in_either_order() -> None:
    msg = JointState(name=[names.RIGHT_WHEEL, names.LEFT_WHEEL], velocity=[3.0, -1.0])
    msg.header.stamp = codec.time_msg(5)
    assert codec.decode_wheel_cmd(msg) == (5, -1.0, 3.0)


@pytest.mark.parametrize("joints, velocity, detail", [
    (["left", "right"], [0.0, 0.0], "names ['left', 'right'] with 2 velocities"),
    (["left_wheel", "left_wheel"], [0.0, 0.0], "names ['left_wheel', 'left_wheel'] with 2"),
    (["left_wheel", "right_wheel"], [0.0], "names ['left_wheel', 'right_wheel'] with 1"),
    (["left_wheel"], [0.0], "names ['left_wheel'] with 1 velocities"),
])
def test_wheel_cmd_wrong_joint_names(joints: list[str], velocity: list[float],
                                     detail: str) -> None:
    msg = JointState(name=joints, velocity=velocity)
    err = _raises(codec.decode_wheel_cmd, msg)
    assert str(err).startswith(f"wheel_cmd: {detail}")
    assert str(err).endswith("expected ['left_wheel', 'right_wheel'] with 2")


@pytest.mark.parametrize("left, right, message", [
    (math.nan, 0.0, "wheel_cmd: left_wheel velocity nan rad/s, expected finite"),
    (0.0, math.inf, "wheel_cmd: right_wheel velocity inf rad/s, expected finite"),
    (-math.inf, 0.0, "wheel_cmd: left_wheel velocity -inf rad/s, expected finite"),
])
def test_wheel_cmd_bad_velocity(left: float, right: float, message: str) -> None:
    msg = codec.encode_wheel_cmd(0, left, right)
    assert str(_raises(codec.decode_wheel_cmd, msg)) == message


# --- poses ----------------------------------------------------------------------------------


@pytest.mark.parametrize("heading", [0.0, 0.5, -1.0, 2.0, -3.1, 3.1, math.pi - 1e-9,
                                     -math.pi + 1e-9, math.pi / 2])
def test_pose_round_trip(heading: float) -> None:
    msg = codec.encode_pose(0.25, 0.75, heading, 42)
    assert msg.header.frame_id == "arena"
    assert codec.stamp_ns(msg.header.stamp) == 42
    x, y, back = codec.decode_pose(msg)
    assert (x, y) == (0.25, 0.75)
    assert back == pytest.approx(heading, abs=1e-12)
    q = msg.pose.orientation
    assert q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w == pytest.approx(1.0, abs=1e-15)


def test_pose_heading_outside_the_range_comes_back_wrapped() -> None:
    _, _, back = codec.decode_pose(codec.encode_pose(0.0, 0.0, 4.0, 0))
    assert back == pytest.approx(4.0 - 2 * math.pi, abs=1e-12)


# --- images ---------------------------------------------------------------------------------


def test_rgb_image_round_trip() -> None:
    pixels = np.random.default_rng(1).integers(0, 256, (5, 7, 3)).astype(np.uint8)
    msg = codec.encode_rgb_image(pixels, 11)
    assert (msg.height, msg.width, msg.step, msg.encoding) == (5, 7, 21, "rgb8")
    assert msg.header.frame_id == "arena"
    np.testing.assert_array_equal(codec.decode_rgb_image(msg), pixels)


def test_rgb_image_encoder_checks_the_array() -> None:
    with pytest.raises(ValueError, match=r"image array \(4, 4\) uint8 must be \(H, W, 3\) uint8"):
        codec.encode_rgb_image(np.zeros((4, 4), np.uint8), 0)
    with pytest.raises(ValueError, match=r"must be \(H, W, 3\) uint8"):
        codec.encode_rgb_image(np.zeros((4, 4, 3), np.float64), 0)


def test_rgb_image_wrong_encoding_or_step() -> None:
    msg = codec.encode_rgb_image(np.zeros((5, 7, 3), np.uint8), 0)
    msg.encoding = "bgr8"
    assert str(_raises(codec.decode_rgb_image, msg)) == (
        "pheromone_image: encoding 'bgr8' step 21, expected 'rgb8' with step 21")
    msg = codec.encode_rgb_image(np.zeros((5, 7, 3), np.uint8), 0)
    msg.step = 24
    assert str(_raises(codec.decode_rgb_image, msg)) == (
        "pheromone_image: encoding 'rgb8' step 24, expected 'rgb8' with step 21")


def test_rgb_image_wrong_data_size() -> None:
    # A truncated image is malformed: MessageFormatError, not numpy's reshape error.
    msg = codec.encode_rgb_image(np.zeros((5, 7, 3), np.uint8), 0)
    msg.data = msg.data[:-3]
    err = _raises(codec.decode_rgb_image, msg)
    assert err.kind == "pheromone_image"
    assert "102" in str(err) and "105" in str(err)  # bytes found and expected


def test_a_status_array_decodes_to_its_first_status_key_values() -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray(status=[
        DiagnosticStatus(values=[KeyValue(key="state", value="running"),
                                 KeyValue(key="lost", value="")]),
        DiagnosticStatus(values=[KeyValue(key="other", value="x")])])
    assert codec.decode_status(msg) == {"state": "running", "lost": ""}
    assert codec.decode_status(DiagnosticArray()) == {}


def test_the_trial_state_and_time_decode_from_the_status() -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    from colcos_arena.node.publish import status_array

    def status(**values: str) -> DiagnosticArray:
        return status_array(values, warn=False, hardware_id="test", stamp=0)

    assert codec.decode_trial(status(state="running", sim_time_s="1.400")) == ("running", 1.4)
    assert codec.decode_trial(status(state="waiting")) == ("waiting", 0.0)
    for bad in ("x", "nan", "-2.0", "inf"):
        assert codec.decode_trial(status(state="finished", sim_time_s=bad)) == ("finished", 0.0)
    assert codec.decode_trial(DiagnosticArray()) == ("", 0.0)
