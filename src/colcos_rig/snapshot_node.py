"""``colcos-tracker snapshot FRAME.png``: save one frame of the camera topic the tracker
reads (parameters ``image_topic``, ``image_reliability`` as the tracker's), e.g. the frame of
the display's corner markers that ``colcos-tracker calibrate`` needs."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Image

from colcos_interfaces_py import names
from colcos_interfaces_py.errors import InterfaceError, MessageFormatError
from colcos_runtime import rosmain
from colcos_rig.tracker_node import camera_frame, camera_qos


def frame_bgr(msg: Image) -> np.ndarray:
    """The frame of a camera Image as OpenCV writes it (mono, or BGR)."""
    frame, order = camera_frame(msg)
    return cv2.cvtColor(frame, cv2.COLOR_RGB2BGR) if order == "rgb" else frame


class SnapshotNode(Node):
    """Keeps the ``skip + 1``-th frame of the camera topic."""

    def __init__(self, skip: int) -> None:
        super().__init__("tracker_snapshot")
        self.topic = str(self.declare_parameter(
            "image_topic", names.CAMERA_IMAGE,
            ParameterDescriptor(description="camera sensor_msgs/Image topic",
                                read_only=True)).value)
        reliability = str(self.declare_parameter(
            "image_reliability", "reliable",
            ParameterDescriptor(description="reliable or best_effort",
                                read_only=True)).value)
        self.skip = skip
        self.frame: np.ndarray | None = None
        self.sub = self.create_subscription(Image, self.topic, self._on_image,
                                            camera_qos(reliability))

    def _on_image(self, msg: Image) -> None:
        if self.frame is not None:
            return
        if self.skip > 0:
            self.skip -= 1
            return
        self.frame = frame_bgr(msg)


def snapshot_main(argv: list[str], plain: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="colcos-tracker snapshot",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("frame", type=Path, help="where to write the frame (PNG: lossless)")
    parser.add_argument("--timeout", type=float, default=30.0,
                        help="seconds to wait for a frame (default 30)")
    parser.add_argument("--skip", type=int, default=0,
                        help="frames to let pass first (default 0)")
    args = parser.parse_args(plain)
    if not args.timeout > 0 or args.skip < 0:
        print(f"colcos-tracker snapshot: --timeout {args.timeout} / --skip {args.skip}: "
              "expected seconds > 0 and frames >= 0", file=sys.stderr)
        return 2
    rosmain.init(argv)
    node: SnapshotNode | None = None
    try:
        node = SnapshotNode(args.skip)
        executor = rosmain.executor_for(node)
        deadline = time.monotonic() + args.timeout
        while node.frame is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        if node.frame is None:
            print(f"colcos-tracker snapshot: no frame on {node.topic} in {args.timeout} s",
                  file=sys.stderr)
            return 1
        if not cv2.imwrite(str(args.frame), node.frame):
            print(f"colcos-tracker snapshot: cannot write {args.frame}", file=sys.stderr)
            return 2
        print(f"wrote {args.frame} ({node.frame.shape[1]}x{node.frame.shape[0]} px from "
              f"{node.topic})")
        return 0
    except (InterfaceError, MessageFormatError) as err:
        print(f"colcos-tracker snapshot: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        if node is not None:
            node.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.try_shutdown()
