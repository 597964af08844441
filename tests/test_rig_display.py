"""colcos-display, headless (SDL dummy video driver): the surface holds exactly the image,
and the calibration markers where the tracker expects them; the surface as published on
/display/surface."""

from __future__ import annotations

import numpy as np
import pytest
from support import BIN
from rosprobe import _Participant
from sensor_msgs.msg import Image
from std_srvs.srv import SetBool, Trigger

from colcos_interfaces_py.world import ArenaConfig
from colcos_interfaces_py import codec, names
from colcos_runtime import qos

ARENA = ArenaConfig()


@pytest.fixture
def screen_out(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    from colcos_rig import screen_out
    return screen_out


def test_surface_equals_the_image_and_markers_sit_on_the_layout(screen_out):
    from colcos_rig.detection import MarkerDetector
    from colcos_rig.markers import calibration_corners_px
    from colcos_rig.rig_config import CalibrationLayout
    image = np.random.default_rng(3).integers(0, 256, (1080, 1920, 3), dtype=np.uint8)
    layout = CalibrationLayout()
    screen = screen_out.Screen(ARENA, fullscreen=True)
    try:
        screen.show(image)
        assert np.array_equal(screen.pixels(), image)
        shown = screen_out.compose(image, ARENA, True, layout, "DICT_4X4_50")
        screen.show(shown)
        assert np.array_equal(screen.pixels(), shown)
    finally:
        screen.close()
    # Outside the markers' white squares the image is untouched.
    expect = image.copy()
    q, s = layout.quiet_px, layout.size_px
    corners = calibration_corners_px(layout, ARENA)
    for c in corners:
        col, row = c[0].astype(int)
        expect[row - q:row + s + q, col - q:col + s + q] = shown[row - q:row + s + q,
                                                                 col - q:col + s + q]
    assert np.array_equal(shown, expect)
    # The detector finds each marker with its corners at the layout's pixel edges
    # (OpenCV puts pixel centres at integers, so edges are at -0.5).
    ids, found = MarkerDetector("DICT_4X4_50", large=True).detect(shown)
    assert sorted(ids.tolist()) == [0, 1, 2, 3]
    for k, marker in enumerate(layout.ids):
        got = found[ids.tolist().index(marker)]
        assert np.abs(got - (corners[k] - 0.5)).max() < 0.6
    with pytest.raises(ValueError, match=r"pheromone image \(1080, 1919, 3\) uint8: expected "
                                         r"\(1080, 1920, 3\) uint8"):
        screen_out.compose(image[:, 1:], ARENA, False, layout, "DICT_4X4_50")


def _call(part: _Participant, client, request, timeout: float = 10.0):
    assert client.wait_for_service(timeout_sec=timeout), client.srv_name
    future = client.call_async(request)
    assert part.spin_until(future.done, timeout)
    return future.result()


def test_display_node_shows_images_and_markers_on_demand(procs, ros_env, tmp_path, screen_out):
    import cv2

    from colcos_rig.rig_config import CalibrationLayout
    shot = tmp_path / "shot.png"
    procs.env["SDL_VIDEODRIVER"] = "dummy"
    procs.start("display", [str(BIN / "colcos-display"), "--ros-args", "-p",
                            f"screenshot_path:={shot}"])
    part = _Participant("probe", int(ros_env["ROS_DOMAIN_ID"]))
    try:
        pub = part.node.create_publisher(Image, names.PHEROMONE_IMAGE, qos.PHEROMONE_IMAGE_QOS)
        markers = part.node.create_client(SetBool, "/display/show_calibration_markers")
        save = part.node.create_client(Trigger, "/display/save_screenshot")
        image = np.zeros((1080, 1920, 3), dtype=np.uint8)
        image[..., 2] = np.arange(1920, dtype=np.uint8)[None, :]
        image[300:400, 500:900, 0] = 200
        pub.publish(codec.encode_rgb_image(image, 0))

        def screenshot() -> np.ndarray:
            answer = _call(part, save, Trigger.Request())
            assert answer.success, answer.message
            return cv2.imread(str(shot))[..., ::-1]

        assert part.spin_until(lambda: pub.get_subscription_count() == 1, 20.0)
        deadline_ok = part.spin_until(lambda: np.array_equal(screenshot(), image), 10.0)
        assert deadline_ok, "the screen never showed the published image"
        answer = _call(part, markers, SetBool.Request(data=True))
        assert (answer.success, answer.message) == (True, "calibration markers shown")
        expected = screen_out.compose(image, ARENA, True, CalibrationLayout(),
                                      "DICT_4X4_50")
        assert np.array_equal(screenshot(), expected)
        assert _call(part, markers, SetBool.Request(data=False)).message == \
            "calibration markers hidden"
        assert np.array_equal(screenshot(), image)
    finally:
        part.close()


def test_display_publishes_its_surface_after_each_redraw_and_periodically(procs, ros_env,
                                                                          tmp_path, screen_out):
    import cv2

    from colcos_rig.rig_config import CalibrationLayout
    shot = tmp_path / "shot.png"
    procs.env["SDL_VIDEODRIVER"] = "dummy"
    procs.start("display", [str(BIN / "colcos-display"), "--ros-args", "-p",
                            f"screenshot_path:={shot}", "-p", "surface_period_s:=0.5"])
    part = _Participant("probe", int(ros_env["ROS_DOMAIN_ID"]))
    surfaces: list[tuple[int, np.ndarray]] = []
    try:
        part.node.create_subscription(
            Image, names.DISPLAY_SURFACE,
            lambda m: surfaces.append((m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec,
                                       codec.decode_rgb_image(m))),
            qos.DISPLAY_SURFACE_QOS)
        pub = part.node.create_publisher(Image, names.PHEROMONE_IMAGE, qos.PHEROMONE_IMAGE_QOS)
        markers = part.node.create_client(SetBool, "/display/show_calibration_markers")
        save = part.node.create_client(Trigger, "/display/save_screenshot")
        # Before any pheromone image the display shows black, and says so at once.
        assert part.spin_until(lambda: surfaces, 20.0), "no surface published"
        assert np.array_equal(surfaces[-1][1], np.zeros((1080, 1920, 3), dtype=np.uint8))
        image = np.zeros((1080, 1920, 3), dtype=np.uint8)
        image[..., 1] = np.arange(1080, dtype=np.uint16)[:, None] % 256
        image[200:700, 300:1500, 2] = 180
        assert part.spin_until(lambda: pub.get_subscription_count() == 1, 20.0)
        pub.publish(codec.encode_rgb_image(image, 0))
        assert part.spin_until(lambda: np.array_equal(surfaces[-1][1], image), 10.0), \
            "the surface never became the published image"
        answer = _call(part, markers, SetBool.Request(data=True))
        assert (answer.success, answer.message) == (True, "calibration markers shown")
        shown = screen_out.compose(image, ARENA, True, CalibrationLayout(), "DICT_4X4_50")
        # The toggle's redraw is published before the service answers: the latest surface
        # (or one right behind it) is the screen with the markers, as the screenshot is.
        assert part.spin_until(lambda: np.array_equal(surfaces[-1][1], shown), 5.0)
        answer = _call(part, save, Trigger.Request())
        assert answer.success, answer.message
        assert np.array_equal(cv2.imread(str(shot))[..., ::-1], shown)
        # With nothing redrawn, the same surface comes every 0.5 s of wall time.
        count = len(surfaces)
        assert part.spin_until(lambda: len(surfaces) >= count + 4, 15.0)
        periodic = surfaces[count:]
        assert all(np.array_equal(s, shown) for _, s in periodic)
        gaps = np.diff([stamp for stamp, _ in periodic]) / 1e9
        # A timer call that load delays is followed by an early one: the mean keeps the period.
        assert (gaps > 0.05).all() and 0.4 < gaps.mean() < 0.75, gaps
    finally:
        part.close()


def test_display_refuses_a_surface_period_out_of_range(procs):
    procs.env["SDL_VIDEODRIVER"] = "dummy"
    done = procs.run([str(BIN / "colcos-display"), "--ros-args", "-p",
                      "surface_period_s:=61.0"], 60)
    assert done.returncode == 2, done.stderr
    assert "colcos-display: parameter surface_period_s: Invalid parameter value (61.0)" in \
        done.stderr
    assert "out of range Min: 0.0, Max: 60.0, value: 61.0" in done.stderr
