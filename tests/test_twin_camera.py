"""The twin's camera: its homography (straight down, tilted and yawed, against projections by
hand), the cameras it refuses, hidden markers, and its frames through the real calibration
and tracker (every robot within 1 mm and 1 degree, a hidden one not found)."""

from __future__ import annotations

import math
import re

import cv2
import numpy as np
import pytest

from colcos_interfaces_py.world import ArenaConfig
from colcos_rig.calibration import apply_homography, calibrate
from colcos_rig.rig_config import load_rig_config
from colcos_rig.screen_out import compose
from colcos_rig.tracker import Tracker, heading_error
from colcos_twin import camera
from colcos_twin.camera import TwinCamera, check_view, marker_dictionary
from colcos_twin.config import CameraSettings, Hidden, load_twin_config
from colcos_twin.errors import TwinConfigError, TwinError

ARENA = ArenaConfig()  # 1.43 x 0.80 m, 1920 x 1080 px
ROBOTS = {f"robot_{i}": 9 + i for i in range(1, 9)}
RIG = load_rig_config({"robots": ROBOTS})
POSITION_TOL_M = 0.001
HEADING_TOL_RAD = math.radians(1.0)
VIEW_HINT = ("expected the whole screen in view (raise position_m[2], lower focal_px or "
             "tilt_deg, or move the camera over the screen)")


def pheromone_screen() -> np.ndarray:
    yy, xx = np.mgrid[0:ARENA.pixels_y, 0:ARENA.pixels_x]
    screen = np.zeros((ARENA.pixels_y, ARENA.pixels_x, 3), dtype=np.uint8)
    screen[..., 2] = 255 * np.exp(-((xx - 600) ** 2 + (yy - 500) ** 2) / (2 * 150.0 ** 2))
    screen[..., 0] = 200 * np.exp(-((xx - 1400) ** 2 + (yy - 300) ** 2) / (2 * 100.0 ** 2))
    return screen


def poses_for(seed: int) -> np.ndarray:
    """8 robots: one pair 4.5 cm apart (bodies nearly touching), two 3 cm from the edges."""
    rng = np.random.default_rng(seed)
    points = list(np.array([[0.03, 0.03], [1.40, 0.77], [0.70, 0.40], [0.745, 0.40]]))
    while len(points) < 8:
        p = rng.uniform([0.03, 0.03], [1.40, 0.77])
        if min(np.hypot(*(p - q)) for q in points) > 0.05:
            points.append(p)
    return np.column_stack([points, rng.uniform(-math.pi, math.pi, 8)])


def test_a_straight_down_camera_maps_the_centre_to_the_image_centre():
    settings = CameraSettings(image_width_px=1280, image_height_px=720, focal_px=1100.0,
                              position_m=(0.715, 0.40, 1.40))
    h = camera.cam_from_arena(settings)
    # Pixel centres at integers: the image centre is ((1280 - 1) / 2, (720 - 1) / 2).
    assert np.abs(apply_homography(h, np.array([0.715, 0.40])) - [639.5, 359.5]).max() < 1e-9
    # Columns along +x, rows along -y: u = 639.5 + f (x - 0.715) / 1.4,
    # v = 359.5 - f (y - 0.4) / 1.4, so the corners sit symmetrically about the centre.
    du, dv = 1100.0 * 0.715 / 1.4, 1100.0 * 0.40 / 1.4
    expected = np.array([[639.5 - du, 359.5 + dv], [639.5 + du, 359.5 + dv],
                         [639.5 + du, 359.5 - dv], [639.5 - du, 359.5 - dv]])
    got = apply_homography(h, camera.screen_corners_m(ARENA))
    assert np.abs(got - expected).max() < 1e-9
    # The third coordinate is the depth: 1.4 m for every point of the screen.
    assert np.abs(np.array([0.3, 0.7, 1.0]) @ h[2] - 1.4) < 1e-12
    check_view(settings, ARENA)
    check_view(CameraSettings(), ARENA)


@pytest.mark.parametrize("tilt, yaw", [(20.0, 30.0), (-15.0, -100.0), (0.0, 180.0)])
def test_a_tilted_yawed_camera_projects_as_by_hand(tilt, yaw):
    settings = CameraSettings(position_m=(0.6, 0.3, 1.6), tilt_deg=tilt, yaw_deg=yaw,
                              focal_px=900.0)
    t, y = math.radians(tilt), math.radians(yaw)
    # The camera's axes in the arena frame: the untilted view (right +x, down -y, forward
    # -z) turned about x by the tilt, then about the vertical by the yaw.
    right = np.array([math.cos(y), math.sin(y), 0.0])
    down = np.array([math.sin(y) * math.cos(t), -math.cos(y) * math.cos(t), -math.sin(t)])
    forward = np.array([-math.sin(y) * math.sin(t), math.cos(y) * math.sin(t), -math.cos(t)])
    centre = np.array(settings.position_m)
    cx, cy = (1920 - 1) / 2, (1080 - 1) / 2
    h = camera.cam_from_arena(settings)
    points = np.vstack([camera.screen_corners_m(ARENA), [[0.715, 0.4], [0.1, 0.7]]])
    for x, yy in points:
        d = np.array([x, yy, 0.0]) - centre
        by_hand = (cx + 900.0 * (d @ right) / (d @ forward),
                   cy + 900.0 * (d @ down) / (d @ forward))
        q = h @ np.array([x, yy, 1.0])
        assert abs(q[2] - d @ forward) < 1e-12
        assert np.abs(q[:2] / q[2] - by_hand).max() < 1e-9
    # And as OpenCV projects 3-D points with that rotation and translation.
    r = camera.rotation(settings)
    cv_points, _ = cv2.projectPoints(np.column_stack([points, np.zeros(len(points))]),
                                     cv2.Rodrigues(r)[0], -r @ centre,
                                     camera.intrinsics(settings), None)
    assert np.abs(cv_points.reshape(-1, 2) - apply_homography(h, points)).max() < 1e-6


def test_cameras_that_do_not_see_the_whole_screen_are_refused():
    def refused(message: str, **settings):
        with pytest.raises(TwinConfigError, match=f"^{re.escape(message)}$"):
            check_view(CameraSettings(**settings), ARENA)

    for z in (0.0, -0.5):
        refused(f"twin.camera.position_m[2] = {z!r}: expected > 0 (the camera above the "
                "screen, which is the plane z = 0)", position_m=(0.715, 0.4, z))
    # Too low: at 0.5 m the corner (0, 0) is at 959.5 - 1650 * 0.715 / 0.5 = -1400.0,
    # 539.5 + 1650 * 0.4 / 0.5 = 1859.5.
    refused("twin.camera: the screen corner (0, 0) m is at pixel (-1400.0, 1859.5), outside "
            f"the 1920x1080 image; {VIEW_HINT}", position_m=(0.715, 0.4, 0.5))
    # Off to one side: the corner (1.43, 0) at 959.5 + 1650 * 0.93 / 1.4 = 2055.6.
    refused("twin.camera: the screen corner (1.43, 0) m is at pixel (2055.6, 1010.9), "
            f"outside the 1920x1080 image; {VIEW_HINT}", position_m=(0.5, 0.4, 1.4))
    # Looking away at 20 cm: the far edge (y = 0.8) lies behind the image plane.
    refused("twin.camera: the screen corner (1.43, 0.8) m is behind the camera (position_m "
            "[0.715, 0.4, 0.2], tilt_deg -60, yaw_deg 0); expected the whole screen in view",
            position_m=(0.715, 0.4, 0.2), tilt_deg=-60.0)
    # The default lens on a smaller image: 639.5 - 1650 * 0.715 / 1.4, 359.5 + 1650 * 0.4 / 1.4.
    refused("twin.camera: the screen corner (0, 0) m is at pixel (-203.2, 830.9), outside the "
            f"1280x720 image; {VIEW_HINT}", image_width_px=1280, image_height_px=720)
    with pytest.raises(TwinConfigError, match=r"^twin.camera: the screen corner"):
        TwinCamera(CameraSettings(position_m=(0.715, 0.4, 0.5)), RIG)


def test_unknown_dictionary_and_hidden_robot_are_refused_naming_the_key():
    valid = ", ".join(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
    with pytest.raises(TwinConfigError) as err:
        marker_dictionary("DICT_9X9")
    assert str(err.value) == (f"rig tracker.dictionary = 'DICT_9X9': ArUco dictionary "
                              f"'DICT_9X9': expected one of {valid}")
    rig = load_rig_config({"robots": {"robot_1": 10, "robot_2": 11, "robot_3": 12}})
    config = load_twin_config({"hidden": [{"robot": "robot_2"}, {"robot": "robot_9"}]})
    with pytest.raises(TwinConfigError) as err:
        TwinCamera.from_config(config, rig)
    assert str(err.value) == ("twin.hidden[1].robot = 'robot_9': expected a robot of the rig "
                              "YAML (robot_1, robot_2, robot_3)")


def test_hidden_intervals_start_at_from_s_and_last_for_s():
    hidden = (Hidden(robot="robot_1", from_s=5.0, for_s=2.0),
              Hidden(robot="robot_2", from_s=6.0, for_s=0.5),
              Hidden(robot="robot_1", from_s=10.0, for_s=1.0))
    cam = TwinCamera(CameraSettings(), RIG, hidden=hidden)
    got = {t: cam.hidden_at(t) for t in (0.0, 4.999, 5.0, 6.0, 6.4, 6.5, 6.999, 7.0, 10.5)}
    assert got == {0.0: frozenset(), 4.999: frozenset(), 5.0: {"robot_1"},
                   6.0: {"robot_1", "robot_2"}, 6.4: {"robot_1", "robot_2"},
                   6.5: {"robot_1"}, 6.999: {"robot_1"}, 7.0: frozenset(),
                   10.5: {"robot_1"}}


def test_frames_follow_the_seed_and_bad_inputs_are_refused():
    screen = pheromone_screen()
    poses = poses_for(1)[:2]
    a, b = TwinCamera(CameraSettings(), RIG, seed=4), TwinCamera(CameraSettings(), RIG, seed=4)
    first = a.render(screen, ["robot_1", "robot_2"], poses, 0.0)
    assert first.shape == (1080, 1920, 3) and first.dtype == np.uint8
    assert np.array_equal(first, b.render(screen, ["robot_1", "robot_2"], poses, 0.0))
    assert not np.array_equal(first, a.render(screen, ["robot_1", "robot_2"], poses, 0.0))
    other = TwinCamera(CameraSettings(), RIG, seed=5).render(
        screen, ["robot_1", "robot_2"], poses, 0.0)
    assert not np.array_equal(first, other)
    with pytest.raises(TwinError, match=re.escape(
            "displayed surface (1080, 1919, 3) uint8: expected (1080, 1920, 3) uint8")):
        a.render(screen[:, 1:], [], np.zeros((0, 3)), 0.0)
    with pytest.raises(TwinError, match=re.escape(
            "poses shape (2, 3): expected (1, 3) for robots ['robot_1']")):
        a.render(screen, ["robot_1"], poses, 0.0)
    with pytest.raises(TwinConfigError, match=re.escape(
            "robot 'robot_9' has no marker in the rig YAML (robots: robot_1, robot_2, robot_3, "
            "robot_4, robot_5, robot_6, robot_7, robot_8)")):
        a.render(screen, ["robot_1", "robot_9"], poses, 0.0)


@pytest.fixture(scope="module")
def calibrated():
    """The default twin camera and a calibration from its frame of the display's markers."""
    cam = TwinCamera(CameraSettings(), RIG, seed=7,
                     hidden=(Hidden(robot="robot_3", from_s=5.0, for_s=2.0),))
    screen = pheromone_screen()
    shown = compose(screen, ARENA, True, RIG.calibration, RIG.tracker.dictionary)
    return cam, screen, calibrate(cam.render(shown, [], np.zeros((0, 3)), 0.0), RIG)


def test_the_calibration_of_a_twin_frame_inverts_the_twin_camera(calibrated):
    cam, _, calibration = calibrated
    assert calibration.image_size == (1920, 1080)
    assert calibration.rms_error_m < 0.0005
    grid = np.stack(np.meshgrid(np.linspace(0, 1.43, 12), np.linspace(0, 0.8, 7)), -1)
    back = apply_homography(calibration.homography, apply_homography(cam.cam_from_arena, grid))
    assert np.abs(back - grid).max() < 0.0005


@pytest.mark.parametrize("grey", [False, True], ids=["colour", "monochrome"])
def test_the_tracker_finds_every_robot_within_1_mm_and_1_degree(calibrated, grey):
    cam, screen, calibration = calibrated
    tracker = Tracker(RIG, calibration)
    worst_pos, worst_heading = 0.0, 0.0
    for seed in (1, 2, 3):
        truth = poses_for(seed)
        got = tracker.poses(cam.render(screen, list(ROBOTS), truth, 0.0, grey=grey))
        assert sorted(got) == sorted(ROBOTS), f"seed {seed}: saw {sorted(got)}"
        for k, robot in enumerate(ROBOTS):
            x, y, heading = got[robot]
            worst_pos = max(worst_pos, math.hypot(x - truth[k, 0], y - truth[k, 1]))
            worst_heading = max(worst_heading,
                                abs(float(heading_error(heading, truth[k, 2]))))
    print(f"worst position error {worst_pos * 1000:.2f} mm, heading "
          f"{math.degrees(worst_heading):.2f} deg")
    assert worst_pos <= POSITION_TOL_M
    assert worst_heading <= HEADING_TOL_RAD
    assert tracker.rejected == {"duplicate": 0, "size": 0, "unknown_id": 0}


def test_a_monochrome_frame_is_the_grey_of_the_colour_frame():
    """Without blur and noise, rendering in grey equals rendering in colour then converting
    (every step is linear), up to rounding."""
    cam = TwinCamera(CameraSettings(blur_sigma_px=0.0, noise_sigma=0.0), RIG)
    truth = poses_for(5)
    colour = cam.render(pheromone_screen(), list(ROBOTS), truth, 0.0)
    grey = cam.render(pheromone_screen(), list(ROBOTS), truth, 0.0, grey=True)
    assert grey.shape == (1080, 1920) and grey.dtype == np.uint8
    difference = np.abs(grey.astype(int) - cv2.cvtColor(colour, cv2.COLOR_RGB2GRAY))
    assert difference.max() <= 2 and (difference > 0).mean() < 0.05


def test_a_hidden_marker_is_not_found_but_its_body_is_drawn(calibrated):
    cam, screen, calibration = calibrated
    tracker = Tracker(RIG, calibration)
    truth = poses_for(4)
    seen = {t: tracker.poses(cam.render(screen, list(ROBOTS), truth, t))
            for t in (4.9, 5.0, 6.9, 7.0)}
    assert {t: sorted(set(ROBOTS) - set(s)) for t, s in seen.items()} == {
        4.9: [], 5.0: ["robot_3"], 6.9: ["robot_3"], 7.0: []}
    # Where robot_3's marker was, the camera sees its blank card (grey 235, noise 3, blur).
    frame = cam.render(screen, list(ROBOTS), truth, 6.0)
    col, row = np.rint(apply_homography(cam.cam_from_arena, truth[2, :2])).astype(int)
    patch = frame[row - 3:row + 4, col - 3:col + 4].astype(float)
    assert np.abs(patch.mean(axis=(0, 1)) - 235.0).max() < 3.0
