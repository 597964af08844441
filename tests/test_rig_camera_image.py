"""camera_image: a camera Image's pixels, the camera subscription's parameters and QoS."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, ReliabilityPolicy
from sensor_msgs.msg import Image

from colcos_interfaces_py import codec
from colcos_interfaces_py.errors import MessageFormatError
from colcos_rig.camera_image import (camera_frame, camera_qos, decode_camera_image,
                                     declare_camera)
from colcos_rig.errors import ConfigError

RGB = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3) * 13


def _image(pixels: np.ndarray, encoding: str, step: int | None = None) -> Image:
    height, width = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else 3
    return Image(height=height, width=width, encoding=encoding,
                 step=width * channels if step is None else step, data=pixels.tobytes())


def test_each_encoding_gives_its_pixels_and_their_order():
    frame, order = camera_frame(codec.encode_rgb_image(RGB, 0))
    assert order == "rgb" and np.array_equal(frame, RGB)
    bgr = RGB[..., ::-1].copy()
    frame, order = camera_frame(_image(bgr, "bgr8"))
    assert order == "bgr" and np.array_equal(frame, bgr)
    mono = RGB[..., 0].copy()
    frame, order = camera_frame(_image(mono, "mono8"))
    assert order == "mono" and np.array_equal(frame, mono)


def test_the_grey_frame_is_the_same_from_rgb_and_bgr_and_mono_is_kept():
    grey = cv2.cvtColor(RGB, cv2.COLOR_RGB2GRAY)
    assert np.array_equal(decode_camera_image(codec.encode_rgb_image(RGB, 0)), grey)
    assert np.array_equal(decode_camera_image(_image(RGB[..., ::-1].copy(), "bgr8")), grey)
    assert np.array_equal(decode_camera_image(_image(grey, "mono8")), grey)


def test_an_unknown_encoding_or_a_wrong_step_is_refused_with_the_values():
    with pytest.raises(MessageFormatError) as err:
        camera_frame(_image(RGB, "yuv422"))
    assert str(err.value) == ("camera image: encoding 'yuv422', expected 'mono8', 'rgb8' or "
                              "'bgr8'")
    with pytest.raises(MessageFormatError) as err:
        camera_frame(_image(RGB[..., 0].copy(), "mono8", step=4))
    assert str(err.value) == "camera image: step 4 with 6 bytes, expected 3 with 6"


def test_the_qos_keeps_the_last_frame_reliable_or_best_effort():
    for name, policy in (("reliable", ReliabilityPolicy.RELIABLE),
                         ("best_effort", ReliabilityPolicy.BEST_EFFORT)):
        profile = camera_qos(name)
        assert (profile.depth, profile.history, profile.reliability) == (
            1, HistoryPolicy.KEEP_LAST, policy)
    with pytest.raises(ConfigError) as err:
        camera_qos("fast")
    assert str(err.value) == ("parameter image_reliability 'fast': expected 'reliable' or "
                              "'best_effort'")


def _declared(procs, overrides: list[str]):
    context = Context()
    rclpy.init(args=["test", "--ros-args", *overrides], context=context,
               domain_id=int(procs.env["ROS_DOMAIN_ID"]))
    node = Node("camera_reader", context=context)
    try:
        camera = declare_camera(node)
        described = {name: node.describe_parameter(name)
                     for name in ("image_topic", "image_reliability")}
        return camera, described
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_declared_parameters_are_read_only_with_defaults_and_give_the_subscription(procs):
    camera, described = _declared(procs, [])
    assert camera.topic == "/camera/image_raw"
    assert camera.qos.reliability == ReliabilityPolicy.RELIABLE
    assert all(d.read_only for d in described.values())
    assert described["image_reliability"].additional_constraints == (
        "one of: reliable, best_effort")
    camera, _ = _declared(procs, ["-p", "image_topic:=/cam/x",
                                  "-p", "image_reliability:=best_effort"])
    assert (camera.topic, camera.qos.reliability) == ("/cam/x", ReliabilityPolicy.BEST_EFFORT)
    with pytest.raises(ConfigError, match="image_reliability 'often'"):
        _declared(procs, ["-p", "image_reliability:=often"])
