"""``colcos-tracker``: robot poses from a camera's images (ArUco markers, calibrated homography).

``colcos-tracker --config rig.yaml --calibration calib.yaml`` subscribes to the camera
Image (parameter ``image_topic``) and publishes ``/<robot>/tracked_pose`` for every robot it
sees, and ``/tracker/status`` (which robots are lost). ``colcos-tracker snapshot FRAME.png``
saves one camera frame; ``colcos-tracker calibrate FRAME.png -o calib.yaml`` makes the
calibration from a camera frame of the screen's corner markers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import Image

from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_interfaces_py.errors import InterfaceError, MessageFormatError
from colcos_runtime.commands import dispatch
from colcos_runtime.parameters import reject_changes
from colcos_runtime.rosmain import spin_node
from colcos_rig.calibration import Calibration, calibrate
from colcos_rig.camera_image import decode_camera_image, declare_camera
from colcos_rig.errors import CalibrationError
from colcos_rig.rig_config import RigConfig, read_rig_config
from colcos_rig.snapshot_node import snapshot_main
from colcos_rig.tracker import Tracker

NO_CALIBRATION = (
    "no calibration given (--calibration FILE). Make one: show the corner markers with "
    "'colcos-display --ros-args -p calibration_markers:=true', save a camera frame of the "
    "whole screen as FRAME.png, run 'colcos-tracker calibrate FRAME.png -o calib.yaml "
    "[--config rig.yaml]', then start 'colcos-tracker --config rig.yaml --calibration "
    "calib.yaml'")


class TrackerNode(Node):
    """Detects the robots' markers in each camera frame and publishes their poses."""

    def __init__(self, config: RigConfig, calibration: Calibration) -> None:
        super().__init__(names.TRACKER_NODE)
        self.tracker = Tracker(config, calibration)
        camera = declare_camera(self)
        self.status_period_s = float(self.declare_parameter(
            "status_period_s", 1.0,
            ParameterDescriptor(description="period of /tracker/status (also sent on every "
                                "change)", read_only=True)).value)
        self.add_on_set_parameters_callback(reject_changes)
        self.pose_pubs = {r: self.create_publisher(
            PoseStamped, names.robot_topic(r, names.TRACKED_POSE), qos.POSE_QOS)
            for r in self.tracker.robots}
        self.status_pub = self.create_publisher(DiagnosticArray, names.NODE_STATUS,
                                                qos.STATUS_QOS)
        self.sub = self.create_subscription(Image, camera.topic, self._on_image, camera.qos)
        self.timer = self.create_timer(self.status_period_s, self._publish_status)
        self.frames = 0
        self.bad_frames = 0
        self.last_stamp = 0
        self.warned: set[str] = set()
        robots = ", ".join(f"{r}=marker {m}" for r, m in config.robots)
        self.get_logger().info(
            f"tracking {robots} on {camera.topic}; "
            f"calibration rms {calibration.rms_error_m * 1000:.2f} mm; lost after "
            f"{config.tracker.lost_after_s} s unseen")

    def _on_image(self, msg: Image) -> None:
        stamp = codec.stamp_ns(msg.header.stamp)
        try:
            frame = decode_camera_image(msg)
            poses = self.tracker.poses(frame)
        except (MessageFormatError, CalibrationError) as err:
            self.bad_frames += 1
            if str(err) not in self.warned:
                self.warned.add(str(err))
                self.get_logger().error(f"camera frame skipped: {err}")
            return
        self.frames += 1
        self.last_stamp = stamp
        for robot, (x, y, heading) in poses.items():
            self.pose_pubs[robot].publish(codec.encode_pose(x, y, heading, stamp))
        change = self.tracker.update(poses, stamp)
        for robot in change.lost:
            self.get_logger().warning(f"{robot} lost: not seen for "
                                      f"{self.tracker.settings.lost_after_s} s")
        for robot in change.found:
            self.get_logger().info(f"{robot} found again")
        if change.lost or change.found:
            self._publish_status()

    def _publish_status(self) -> None:
        t = self.tracker
        values = [KeyValue(key="frames", value=str(self.frames)),
                  KeyValue(key="bad_frames", value=str(self.bad_frames))]
        values += [KeyValue(key=f"rejected_{k}", value=str(v)) for k, v in t.rejected.items()]
        for robot in t.robots:
            seen = t.last_seen[robot]
            values.append(KeyValue(key=robot, value="lost" if robot in t.lost else (
                "seen" if seen is not None else "not seen yet")))
            if seen is not None:
                values.append(KeyValue(key=f"{robot} last_seen_ns", value=str(seen)))
        lost = sorted(t.lost)
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if lost else DiagnosticStatus.OK, name="colcos tracker",
            message=f"lost: {', '.join(lost)}" if lost else "all robots tracked",
            values=values)
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = codec.time_msg(self.last_stamp)
        self.status_pub.publish(msg)


def read_frame(path: Path) -> np.ndarray:
    """Grey uint8 frame of an image file."""
    frame = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if frame is None:
        raise CalibrationError(f"camera frame {str(path)!r} cannot be read as an image")
    return frame


def calibrate_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="colcos-tracker calibrate",
                                     description="homography from a camera frame of the "
                                     "screen's four corner markers")
    parser.add_argument("frame", type=Path, help="camera frame (PNG, JPEG ...)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="calibration YAML")
    parser.add_argument("--config", type=Path, help="rig YAML (arena, calibration layout)")
    args = parser.parse_args(argv)
    try:
        config = read_rig_config(args.config)
        calibration = calibrate(read_frame(args.frame), config)
        calibration.save(args.output)
    except (InterfaceError, OSError) as err:
        print(f"colcos-tracker calibrate: {err}", file=sys.stderr)
        return 2
    print(f"calibration written to {args.output}: corner residual rms "
          f"{calibration.rms_error_m * 1000:.3f} mm, max {calibration.max_error_m * 1000:.3f} mm"
          f" ({calibration.image_size[0]}x{calibration.image_size[1]} px frames)")
    return 0


def tracker_main(argv: list[str], own: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="colcos-tracker", description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="rig YAML (robots: {robot_1: marker id}, "
                        "tracker, calibration, arena)")
    parser.add_argument("--calibration", type=Path, help="calibration YAML made by "
                        "'colcos-tracker calibrate'")
    args = parser.parse_args(own)
    try:
        if args.calibration is None:
            raise CalibrationError(NO_CALIBRATION)
        config = read_rig_config(args.config)
        calibration = Calibration.load(args.calibration)
        Tracker(config, calibration)  # checks robots before ROS starts
    except InterfaceError as err:
        print(f"colcos-tracker: {err}", file=sys.stderr)
        return 2
    return spin_node("colcos-tracker", lambda: TrackerNode(config, calibration), argv,
                     fatal=(InterfaceError,))


def main(argv: list[str] | None = None) -> int:
    return dispatch(sys.argv if argv is None else argv,
                    {"calibrate": lambda _, own: calibrate_main(own),
                     "snapshot": snapshot_main}, tracker_main)

if __name__ == "__main__":
    sys.exit(main())
