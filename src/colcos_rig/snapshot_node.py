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
from rclpy.executors import Executor
from rclpy.node import Node
from sensor_msgs.msg import Image

from colcos_interfaces_py.errors import InterfaceError
from colcos_interfaces_py.interrupt import INTERRUPTED
from colcos_runtime import rosmain
from colcos_rig.camera_image import camera_frame, declare_camera


def frame_bgr(msg: Image) -> np.ndarray:
    """The frame of a camera Image as OpenCV writes it (mono, or BGR)."""
    frame, order = camera_frame(msg)
    return cv2.cvtColor(frame, cv2.COLOR_RGB2BGR) if order == "rgb" else frame


class SnapshotNode(Node):
    """Keeps the ``skip + 1``-th frame of the camera topic."""

    def __init__(self, skip: int) -> None:
        super().__init__("tracker_snapshot")
        camera = declare_camera(self)
        self.topic = camera.topic
        self.skip = skip
        self.frame: np.ndarray | None = None
        self.sub = self.create_subscription(Image, self.topic, self._on_image, camera.qos)

    def _on_image(self, msg: Image) -> None:
        if self.frame is not None:
            return
        if self.skip > 0:
            self.skip -= 1
            return
        self.frame = frame_bgr(msg)


def snapshot_main(argv: list[str], own: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="colcos-tracker snapshot",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("frame", type=Path, help="where to write the frame (PNG: lossless)")
    parser.add_argument("--timeout", type=float, default=30.0,
                        help="seconds to wait for a frame (default 30)")
    parser.add_argument("--skip", type=int, default=0,
                        help="frames to let pass first (default 0)")
    args = parser.parse_args(own)
    if not args.timeout > 0 or args.skip < 0:
        print(f"colcos-tracker snapshot: --timeout {args.timeout} / --skip {args.skip}: "
              "expected seconds > 0 and frames >= 0", file=sys.stderr)
        return 2
    return rosmain.spin_node(
        "colcos-tracker snapshot", lambda: SnapshotNode(args.skip), argv,
        fatal=(InterfaceError,), interrupted=lambda _node: INTERRUPTED,
        spin=lambda node, executor: save_frame(node, executor, args.frame, args.timeout))


def save_frame(node: SnapshotNode, executor: Executor, path: Path, timeout: float) -> int:
    """Spin until the node has its frame (at most ``timeout`` s), write it; the exit code:
    0 written, 1 no frame, 2 not writable (a signal: ``spin_node``'s ``interrupted``, 130)."""
    deadline = time.monotonic() + timeout
    while node.frame is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    if node.frame is None:
        print(f"colcos-tracker snapshot: no frame on {node.topic} in {timeout} s",
              file=sys.stderr)
        return 1
    if not cv2.imwrite(str(path), node.frame):
        print(f"colcos-tracker snapshot: cannot write {path}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({node.frame.shape[1]}x{node.frame.shape[0]} px from {node.topic})")
    return 0
