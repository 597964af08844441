"""The camera Image a driver reads: its pixels, and the subscription's topic and QoS (the
parameters ``image_topic`` and ``image_reliability``, declared alike by every node that
subscribes to the camera)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from colcos_interfaces_py import codec, names
from colcos_interfaces_py.errors import MessageFormatError
from colcos_rig.detection import to_grey
from colcos_rig.errors import ConfigError

RELIABILITIES = ("reliable", "best_effort")


def camera_frame(msg: Image) -> tuple[np.ndarray, str]:
    """The pixels of a camera Image (mono8, rgb8 or bgr8) and their order: ``mono``
    (``[H, W]``), ``rgb`` or ``bgr`` (``[H, W, 3]``)."""
    if msg.encoding == "rgb8":
        return codec.decode_rgb_image(msg), "rgb"
    channels = {"mono8": 1, "bgr8": 3}.get(msg.encoding)
    if channels is None:
        raise MessageFormatError("camera image", f"encoding {msg.encoding!r}, expected "
                                 "'mono8', 'rgb8' or 'bgr8'")
    if msg.step != msg.width * channels or len(msg.data) != msg.height * msg.step:
        raise MessageFormatError("camera image", f"step {msg.step} with {len(msg.data)} bytes, "
                                 f"expected {msg.width * channels} with "
                                 f"{msg.height * msg.width * channels}")
    shape = (msg.height, msg.width) if channels == 1 else (msg.height, msg.width, 3)
    frame = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(shape)
    return frame, "mono" if channels == 1 else "bgr"


def decode_camera_image(msg: Image) -> np.ndarray:
    """Grey uint8 frame of a camera Image (mono8, rgb8 or bgr8)."""
    frame, order = camera_frame(msg)
    return frame if order == "mono" else to_grey(frame, order)


def camera_qos(reliability: str) -> QoSProfile:
    """The camera subscription's QoS: keep the last frame, ``reliable`` or ``best_effort``."""
    if reliability not in RELIABILITIES:
        raise ConfigError(f"parameter image_reliability {reliability!r}: expected "
                          "'reliable' or 'best_effort'")
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliability == "reliable"
                      else ReliabilityPolicy.BEST_EFFORT)


@dataclass(frozen=True)
class CameraSubscription:
    """Where a node reads the camera: the Image topic and the subscription's QoS."""

    topic: str
    qos: QoSProfile


def declare_camera(node: Node) -> CameraSubscription:
    """Declare ``image_topic`` and ``image_reliability`` (read-only) on ``node``; their
    values as a subscription (a reliability other than the two raises ConfigError)."""
    topic = str(node.declare_parameter(
        "image_topic", names.CAMERA_IMAGE,
        ParameterDescriptor(description="camera sensor_msgs/Image topic (mono8, rgb8 or "
                            "bgr8)", read_only=True)).value)
    reliability = str(node.declare_parameter(
        "image_reliability", "reliable",
        ParameterDescriptor(description="QoS of the image subscription: reliable (large "
                            "frames arrive whole; matches reliable publishers) or "
                            "best_effort (matches any publisher)", read_only=True,
                            additional_constraints="one of: reliable, best_effort")).value)
    return CameraSubscription(topic, camera_qos(reliability))
