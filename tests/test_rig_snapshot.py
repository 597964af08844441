"""colcos-tracker snapshot: one frame of the camera topic, as the calibration needs it."""

from __future__ import annotations

import signal
import subprocess
import time

import cv2
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from sensor_msgs.msg import Image

from colcos_interfaces_py import codec, names
from support import BIN

FRAME = np.random.default_rng(5).integers(0, 256, (120, 160, 3), dtype=np.uint8)


def test_snapshot_writes_the_frame_the_camera_publishes(procs, tmp_path):
    context = Context()
    rclpy.init(context=context, domain_id=int(procs.env["ROS_DOMAIN_ID"]))
    node = Node("camera", context=context)
    try:
        pub = node.create_publisher(Image, names.CAMERA_IMAGE, 1)
        snap = subprocess.Popen([str(BIN / "colcos-tracker"), "snapshot",
                                 str(tmp_path / "frame.png")], env=procs.env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while snap.poll() is None and time.monotonic() < deadline:
            pub.publish(codec.encode_rgb_image(FRAME, 0))
            time.sleep(0.1)
        out, err = snap.communicate(timeout=10)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert snap.returncode == 0, err
    assert out == f"wrote {tmp_path / 'frame.png'} (160x120 px from /camera/image_raw)\n"
    written = cv2.imread(str(tmp_path / "frame.png"), cv2.IMREAD_COLOR)
    assert np.array_equal(written, cv2.cvtColor(FRAME, cv2.COLOR_RGB2BGR))


def test_snapshot_without_a_camera_says_so(procs, tmp_path):
    done = procs.run([str(BIN / "colcos-tracker"), "snapshot", str(tmp_path / "f.png"),
                      "--timeout", "1", "--ros-args", "-p", "image_topic:=/cam/x"], 30)
    assert (done.returncode, done.stderr) == (
        1, "colcos-tracker snapshot: no frame on /cam/x in 1.0 s\n")
    assert not (tmp_path / "f.png").exists()
    bad = procs.run([str(BIN / "colcos-tracker"), "snapshot", str(tmp_path / "f.png"),
                     "--timeout", "0"], 30)
    assert bad.returncode == 2 and "expected seconds > 0" in bad.stderr


def test_snapshot_with_an_unknown_reliability_names_it(procs, tmp_path):
    done = procs.run([str(BIN / "colcos-tracker"), "snapshot", str(tmp_path / "f.png"),
                      "--ros-args", "-p", "image_reliability:=often"], 30)
    assert (done.returncode, done.stderr) == (
        2, "colcos-tracker snapshot: parameter image_reliability 'often': expected 'reliable' "
           "or 'best_effort'\n")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_snapshot_stopped_while_waiting_exits_130(procs, tmp_path, signum):
    context = Context()
    rclpy.init(context=context, domain_id=int(procs.env["ROS_DOMAIN_ID"]))
    try:
        node = Node("snapshot_watcher", context=context)
        snap = subprocess.Popen([str(BIN / "colcos-tracker"), "snapshot",
                                 str(tmp_path / "f.png"), "--timeout", "60", "--ros-args", "-p",
                                 "image_topic:=/cam/y"], env=procs.env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while node.count_subscribers("/cam/y") < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert node.count_subscribers("/cam/y") == 1  # waiting for its frame
        snap.send_signal(signum)
        out, err = snap.communicate(timeout=30)
    finally:
        rclpy.shutdown(context=context)
    assert (snap.returncode, out) == (130, "")
    assert not (tmp_path / "f.png").exists()
