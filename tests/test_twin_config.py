"""The twin YAML: bad input in each section refused with the key, the value and what was
expected."""

from __future__ import annotations

import re

import pytest

from colcos_interfaces_py.errors import ConfigError
from colcos_twin.config import CameraSettings, Hidden, load_twin_config

# ---- camera and hidden ------------------------------------------------------------------

CAMERA_KEYS = ("blur_sigma_px, focal_px, image_height_px, image_width_px, noise_sigma, "
               "position_m, rate_hz, tilt_deg, yaw_deg")


@pytest.mark.parametrize("data, message", [
    ({"camera": [1]}, "twin.camera = [1]: expected a mapping of keys"),
    ({"camera": {"fov_deg": 60}},
     f"unknown key twin.camera.fov_deg; valid keys of twin.camera: {CAMERA_KEYS}"),
    ({"camera": {"focal_px": "long"}}, "twin.camera.focal_px = 'long': expected a number"),
    ({"camera": {"focal_px": 5}}, "twin.camera.focal_px = 5.0: expected >= 10.0"),
    ({"camera": {"image_width_px": 1920.5}},
     "twin.camera.image_width_px = 1920.5: expected an integer"),
    ({"camera": {"image_height_px": 32}}, "twin.camera.image_height_px = 32: expected >= 64"),
    ({"camera": {"rate_hz": 0}}, "twin.camera.rate_hz = 0.0: expected > 0.0"),
    ({"camera": {"position_m": [0.7, 0.4]}},
     "twin.camera.position_m = [0.7, 0.4]: expected a list of 3 values"),
    ({"camera": {"position_m": [0.7, 0.4, float("nan")]}},
     "twin.camera.position_m[2] = nan: expected a finite number"),
    ({"camera": {"position_m": "above"}},
     "twin.camera.position_m = 'above': expected a list"),
    ({"camera": {"tilt_deg": 75}}, "twin.camera.tilt_deg = 75.0: expected <= 60.0"),
    ({"camera": {"yaw_deg": True}}, "twin.camera.yaw_deg = True: expected a number"),
    ({"camera": {"blur_sigma_px": -0.5}}, "twin.camera.blur_sigma_px = -0.5: expected >= 0.0"),
    ({"camera": {"noise_sigma": 101}}, "twin.camera.noise_sigma = 101.0: expected <= 100.0"),
    ({"hidden": {"robot": "robot_1"}},
     "twin.hidden = {'robot': 'robot_1'}: expected a list of mappings"),
    ({"hidden": ["robot_1"]}, "twin.hidden[0] = 'robot_1': expected a mapping of keys"),
    ({"hidden": [{"robot": "robot_1", "until_s": 3}]},
     "unknown key twin.hidden[0].until_s; valid keys of twin.hidden[0]: for_s, from_s, robot"),
    ({"hidden": [{"robot": 3}]}, "twin.hidden[0].robot = 3: expected a string"),
    ({"hidden": [{"robot": "robot_1"}, {"robot": "robot_2", "for_s": 0}]},
     "twin.hidden[1].for_s = 0.0: expected > 0.0"),
    ({"hidden": [{"robot": "robot_1", "from_s": -1}]},
     "twin.hidden[0].from_s = -1.0: expected >= 0.0"),
])
def test_bad_camera_and_hidden_sections_are_refused_naming_the_key(data, message):
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        load_twin_config(data)


def test_camera_and_hidden_sections_read_back():
    config = load_twin_config({
        "camera": {"position_m": [0.7, 0.4, 1.5], "tilt_deg": 5, "focal_px": 1600},
        "hidden": [{"robot": "robot_2", "from_s": 3, "for_s": 1.5}, {"robot": "robot_1"}]})
    assert config.camera == CameraSettings(position_m=(0.7, 0.4, 1.5), tilt_deg=5.0,
                                           focal_px=1600.0)
    assert config.hidden == (Hidden(robot="robot_2", from_s=3.0, for_s=1.5),
                             Hidden(robot="robot_1", from_s=5.0, for_s=2.0))
    assert load_twin_config(None).hidden == ()
