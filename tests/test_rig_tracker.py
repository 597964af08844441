"""Camera tracker: synthetic frames of known poses through a known perspective, calibrate
from the screen's corner markers, accuracy, IDs, lost robots; the CLI and the node."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import yaml
from support import BIN
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rosprobe import _Participant
from sensor_msgs.msg import Image

from colcos_interfaces_py.world import ArenaConfig
from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_rig import synthetic
from colcos_rig.calibration import Calibration, apply_homography, calibrate
from colcos_rig.errors import ConfigError
from colcos_rig.markers import draw_calibration_markers, marker_corners_m
from colcos_rig.rig_config import RigConfig, TrackerSettings, load_rig_config
from colcos_rig.tracker import (Tracker, Visibility, correct_parallax, heading_error,
                                marker_sides_m, poses_from_corners)

ARENA = ArenaConfig()
CAMERA = (1920, 1200)
# Arena corners (0,0), (W,0), (W,H), (0,H) in the camera: a tilted, off-centre view.
QUAD = np.array([[150, 1080], [1790, 1120], [1850, 140], [95, 70]], dtype=np.float64)
ROBOTS = {f"robot_{i}": 9 + i for i in range(1, 9)}
POSITION_TOL_M = 0.002
HEADING_TOL_RAD = math.radians(1.0)


def rig_config(**tracker) -> RigConfig:
    return load_rig_config({"robots": ROBOTS, "tracker": tracker})


def pheromone_screen() -> np.ndarray:
    yy, xx = np.mgrid[0:ARENA.pixels_y, 0:ARENA.pixels_x]
    screen = np.zeros((ARENA.pixels_y, ARENA.pixels_x, 3), dtype=np.uint8)
    screen[..., 2] = 255 * np.exp(-((xx - 600) ** 2 + (yy - 500) ** 2) / (2 * 150.0 ** 2))
    screen[..., 0] = 200 * np.exp(-((xx - 1400) ** 2 + (yy - 300) ** 2) / (2 * 100.0 ** 2))
    return screen


@pytest.fixture(scope="module")
def scene():
    """Camera homography, screen image and a calibration from a synthetic camera frame."""
    cam = synthetic.camera_homography(ARENA, QUAD)
    screen = pheromone_screen()
    config = rig_config()
    shown = draw_calibration_markers(screen, config.calibration,
                                     config.tracker.dictionary, ARENA)
    frame = synthetic.render_frame(shown, ARENA, cam, CAMERA, np.zeros((0, 3)), [],
                                   config.tracker.dictionary, rng=np.random.default_rng(7))
    return cam, screen, frame, calibrate(frame, config)


def poses_for(seed: int) -> np.ndarray:
    """8 robots: one pair 4.5 cm apart (bodies nearly touching), two 3 cm from the edges."""
    rng = np.random.default_rng(seed)
    fixed = np.array([[0.03, 0.03], [1.40, 0.77], [0.70, 0.40], [0.745, 0.40]])
    points = list(fixed)
    while len(points) < 8:
        p = rng.uniform([0.03, 0.03], [1.40, 0.77])
        if min(np.hypot(*(p - q)) for q in points) > 0.05:
            points.append(p)
    return np.column_stack([points, rng.uniform(-math.pi, math.pi, 8)])


def test_calibration_matches_the_true_camera(scene):
    cam, _, _, calibration = scene
    assert calibration.image_size == CAMERA
    assert calibration.rms_error_m < 0.0005
    # Camera -> arena of the calibration equals the true camera's inverse over the arena.
    grid = np.stack(np.meshgrid(np.linspace(0, 1.43, 12), np.linspace(0, 0.8, 7)), -1)
    seen = apply_homography(cam, grid)
    back = apply_homography(calibration.homography, seen)
    assert np.abs(back - grid).max() < 0.001


def test_poses_within_2_mm_and_1_degree_no_swaps_on_noisy_frames(scene):
    cam, screen, _, calibration = scene
    config = rig_config()
    tracker = Tracker(config, calibration)
    worst_pos, worst_heading = 0.0, 0.0
    for seed in (1, 2, 3):
        truth = poses_for(seed)
        frame = synthetic.render_frame(screen, ARENA, cam, CAMERA, truth, list(ROBOTS.values()),
                                       config.tracker.dictionary, blur_sigma_px=1.0,
                                       noise_sigma=4.0, rng=np.random.default_rng(seed))
        got = tracker.poses(frame)
        assert sorted(got) == sorted(ROBOTS), f"seed {seed}: saw {sorted(got)}"
        for k, robot in enumerate(ROBOTS):
            x, y, heading = got[robot]
            # No swap: the nearest true pose is this robot's own.
            nearest = int(np.argmin(np.hypot(truth[:, 0] - x, truth[:, 1] - y)))
            assert nearest == k, f"seed {seed}: {robot} found at robot_{nearest + 1}'s pose"
            worst_pos = max(worst_pos, math.hypot(x - truth[k, 0], y - truth[k, 1]))
            worst_heading = max(worst_heading,
                                abs(float(heading_error(heading, truth[k, 2]))))
    print(f"worst position error {worst_pos * 1000:.2f} mm, heading "
          f"{math.degrees(worst_heading):.2f} deg")
    assert worst_pos <= POSITION_TOL_M
    assert worst_heading <= HEADING_TOL_RAD
    assert tracker.rejected == {"duplicate": 0, "size": 0, "unknown_id": 0}


def test_robots_outside_the_view_are_lost_then_found(scene):
    cam, screen, _, calibration = scene
    config = rig_config(lost_after_s=0.3)
    tracker = Tracker(config, calibration)
    truth = poses_for(4)
    outside = truth.copy()
    outside[1] = (-0.3, 0.4, 0.0)  # robot_2 off the screen, outside the camera frame
    outside[5] = (0.7, 1.3, 1.0)  # robot_6 too
    ids = list(ROBOTS.values())
    frames = [synthetic.render_frame(screen, ARENA, cam, CAMERA, p, ids, "DICT_4X4_50",
                                     rng=np.random.default_rng(i))
              for i, p in enumerate((outside, truth))]
    lost = []
    for k in range(5):  # 0.0 .. 0.4 s of image time, robot_2 and robot_6 out of view
        seen = tracker.poses(frames[0])
        assert sorted(seen) == sorted(set(ROBOTS) - {"robot_2", "robot_6"})
        lost.append(tracker.update(seen, k * 100_000_000).lost)
    assert lost == [(), (), (), ("robot_2", "robot_6"), ()]
    change = tracker.update(tracker.poses(frames[1]), 500_000_000)
    assert change == Visibility(lost=(), found=("robot_2", "robot_6"))
    assert tracker.lost == set()


def test_marker_corners_give_back_the_pose_and_parallax_is_undone():
    poses = np.array([[0.3, 0.2, 0.0], [1.0, 0.5, 2.0], [0.5, 0.6, -3.1]])
    corners = marker_corners_m(poses, 0.03)
    assert np.allclose(poses_from_corners(corners), poses, atol=1e-12)
    assert np.allclose(marker_sides_m(corners), 0.03, atol=1e-12)
    # A marker 2 cm above the screen, seen from a camera 1.4 m above (0.7, 0.4):
    settings = TrackerSettings(marker_height_m=0.02, camera_position_m=(0.7, 0.4, 1.4))
    top = np.array([[1.2, 0.1]])
    on_screen = np.array([0.7, 0.4]) + (top - [0.7, 0.4]) * 1.4 / (1.4 - 0.02)
    assert np.allclose(correct_parallax(on_screen, settings), top, atol=1e-15)


def test_config_errors_name_the_value():
    with pytest.raises(ConfigError, match=r"rig robots.robot_2 = 1: that ID is a "
                                          r"calibration marker \(\[0, 1, 2, 3\]\)"):
        load_rig_config({"robots": {"robot_1": 5, "robot_2": 1}})
    with pytest.raises(ConfigError, match=r"rig robots.robot_2 = 5: already robot_1's"):
        load_rig_config({"robots": {"robot_1": 5, "robot_2": 5}})
    with pytest.raises(ConfigError, match=r"robots.robot_1 = 50: expected a marker "
                                          r"ID 0 .. 49 of DICT_4X4_50"):
        load_rig_config({"robots": {"robot_1": 50}})
    with pytest.raises(ConfigError, match=r"ArUco dictionary 'DICT_9X9': expected"):
        load_rig_config({"tracker": {"dictionary": "DICT_9X9"}})
    with pytest.raises(ConfigError, match=r"unknown key rig.camera; valid keys"):
        load_rig_config({"camera": {}})


def test_calibrate_cli_and_refusal_without_calibration(scene, procs, tmp_path):
    cam, screen, frame, _ = scene
    png = tmp_path / "frame.png"
    cv2.imwrite(str(png), frame[..., ::-1])
    out = tmp_path / "calib.yaml"
    done = procs.run([str(BIN / "colcos-tracker"), "calibrate", str(png), "-o", str(out)], 60)
    assert done.returncode == 0, done.stderr
    assert f"calibration written to {out}" in done.stdout
    saved = Calibration.load(out)
    grid = np.array([[0.1, 0.1], [1.3, 0.7], [0.7, 0.4]])
    assert np.abs(apply_homography(
        saved.homography, apply_homography(cam, grid)) - grid).max() < 0.001
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), screen)
    done = procs.run([str(BIN / "colcos-tracker"), "calibrate", str(blank), "-o",
                      str(tmp_path / "x.yaml")], 60)
    assert done.returncode == 2
    assert "calibration markers [0, 1, 2, 3] not found in the frame (found IDs [])" in done.stderr
    done = procs.run([str(BIN / "colcos-tracker")], 60)
    assert done.returncode == 2
    assert "no calibration given (--calibration FILE). Make one:" in done.stderr
    assert "colcos-tracker calibrate FRAME.png -o calib.yaml" in done.stderr


class Camera(_Participant):
    def __init__(self, domain: int) -> None:
        super().__init__("camera", domain)
        self.pub = self.node.create_publisher(Image, "/camera/image_raw", 2)
        self.poses: dict[str, list[tuple[int, tuple[float, float, float]]]] = {}
        self.status: dict[str, str] = {}
        self.subs = [self.node.create_subscription(
            DiagnosticArray, "/tracker/status",
            lambda m: self.status.update({kv.key: kv.value for kv in m.status[0].values}),
            qos.STATUS_QOS)]
        for robot in ROBOTS:
            self.poses[robot] = []
            self.subs.append(self.node.create_subscription(
                PoseStamped, names.robot_topic(robot, names.TRACKED_POSE),
                lambda m, r=robot: self.poses[r].append(
                    (codec.stamp_ns(m.header.stamp), codec.decode_pose(m))), qos.POSE_QOS))


def test_tracker_node_publishes_poses_and_lost_robots(scene, procs, ros_env, tmp_path):
    cam, screen, _, calibration = scene
    calib = tmp_path / "calib.yaml"
    calibration.save(calib)
    rig = tmp_path / "rig.yaml"
    rig.write_text(yaml.safe_dump({"robots": ROBOTS, "tracker": {"lost_after_s": 0.25}}))
    procs.start("tracker", [str(BIN / "colcos-tracker"), "--config", str(rig),
                            "--calibration", str(calib)])
    camera = Camera(int(ros_env["ROS_DOMAIN_ID"]))
    try:
        assert camera.spin_until(lambda: camera.pub.get_subscription_count() == 1, 20.0)
        truth = poses_for(5)
        partial = truth.copy()
        partial[2] = (2.0, 0.4, 0.0)  # robot_3 leaves the view after the first frame
        ids = list(ROBOTS.values())
        frames = [synthetic.render_frame(screen, ARENA, cam, CAMERA, p, ids, "DICT_4X4_50",
                                         rng=np.random.default_rng(1)) for p in (truth, partial)]
        expected = Tracker(rig_config(), calibration).poses(frames[0])
        for k in range(4):  # image time 0.0, 0.1, 0.2, 0.3 s
            msg = codec.encode_rgb_image(frames[min(k, 1)], k * 100_000_000)
            camera.pub.publish(msg)
            assert camera.spin_until(lambda k=k: len(camera.poses["robot_1"]) == k + 1, 10.0)
        assert camera.spin_until(lambda: camera.status.get("robot_3") == "lost", 5.0), \
            camera.status
        assert [s for s, _ in camera.poses["robot_3"]] == [0]
        assert [s for s, _ in camera.poses["robot_1"]] == [0, 100_000_000, 200_000_000,
                                                           300_000_000]
        for robot in ROBOTS:
            _, pose = camera.poses[robot][0]
            assert pose == pytest.approx(expected[robot], abs=1e-9)
        assert {k: camera.status[k] for k in ("frames", "robot_1", "robot_3")} == {
            "frames": "4", "robot_1": "seen", "robot_3": "lost"}
    finally:
        camera.close()
