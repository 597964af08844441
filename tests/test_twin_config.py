"""The twin YAML: bad input in each section refused with the key, the value and what was
expected."""

from __future__ import annotations

import re

import pytest

from colcos_interfaces_py.errors import ConfigError
from colcos_rig.bridge import ProximityModel
from colcos_twin.config import (
    CameraSettings,
    Hidden,
    RadioSettings,
    SensorSettings,
    Silent,
    load_twin_config,
    read_twin_config,
)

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


# ---- sensors ----------------------------------------------------------------------------

SENSOR_KEYS = "dark, gain, ir_ambient_counts, ir_response, noise_counts"


@pytest.mark.parametrize("data, message", [
    ({"sensors": 128}, "twin.sensors = 128: expected a mapping of keys"),
    ({"sensors": {"gian": [1, 1, 1]}},
     f"unknown key twin.sensors.gian; valid keys of twin.sensors: {SENSOR_KEYS}"),
    ({"sensors": {"gain": [128, 128]}},
     "twin.sensors.gain = [128, 128]: expected a list of 3 values"),
    ({"sensors": {"gain": [128, 0, 128]}}, "twin.sensors.gain[1] = 0.0: expected > 0.0"),
    ({"sensors": {"gain": [128, 128, 300]}},
     "twin.sensors.gain[2] = 300.0: expected <= 256.0"),
    ({"sensors": {"dark": [0, -5, 0]}}, "twin.sensors.dark[1] = -5.0: expected >= 0.0"),
    ({"sensors": {"dark": [0, 0, "black"]}},
     "twin.sensors.dark[2] = 'black': expected a number"),
    ({"sensors": {"noise_counts": -1}}, "twin.sensors.noise_counts = -1.0: expected >= 0.0"),
    ({"sensors": {"noise_counts": float("inf")}},
     "twin.sensors.noise_counts = inf: expected a finite number"),
    ({"sensors": {"ir_ambient_counts": 40.5}},
     "twin.sensors.ir_ambient_counts = 40.5: expected an integer"),
    ({"sensors": {"ir_ambient_counts": 60001}},
     "twin.sensors.ir_ambient_counts = 60001: expected <= 60000"),
    ({"sensors": {"ir_response": {"ref_counts": 0}}},
     "twin.sensors.ir_response.ref_counts = 0.0: expected > 0.0"),
    ({"sensors": {"ir_response": {"ref": 0.02}}},
     "unknown key twin.sensors.ir_response.ref; valid keys of twin.sensors.ir_response: "
     "ref_counts, ref_m"),
])
def test_bad_sensors_sections_are_refused_naming_the_key(data, message):
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        load_twin_config(data)


def test_sensors_section_reads_back():
    config = load_twin_config({"sensors": {"gain": [100, 200.5, 64], "dark": [50, 7, 0],
                                           "noise_counts": 3, "ir_ambient_counts": 12,
                                           "ir_response": {"ref_m": 0.03}}})
    assert config.sensors == SensorSettings(gain=(100.0, 200.5, 64.0), dark=(50.0, 7.0, 0.0),
                                            noise_counts=3.0, ir_ambient_counts=12,
                                            ir_response=ProximityModel(ref_m=0.03))
    # The defaults: the contract's 128 counts a level, no dark, no noise; the bridge's IR model.
    assert load_twin_config({}).sensors == SensorSettings(gain=(128.0,) * 3, dark=(0.0,) * 3,
                                                          noise_counts=0.0,
                                                          ir_ambient_counts=40,
                                                          ir_response=ProximityModel())


# ---- radio and silent -------------------------------------------------------------------

RADIO_KEYS = "command_timeout_s, corruption, latency_s, loss"


@pytest.mark.parametrize("data, message", [
    ({"radio": {"loss": 1.5}}, "twin.radio.loss = 1.5: expected <= 1.0"),
    ({"radio": {"loss": -0.1}}, "twin.radio.loss = -0.1: expected >= 0.0"),
    ({"radio": {"loss": "often"}}, "twin.radio.loss = 'often': expected a number"),
    ({"radio": {"corruption": 2}}, "twin.radio.corruption = 2.0: expected <= 1.0"),
    ({"radio": {"corruption": -1e-9}}, "twin.radio.corruption = -1e-09: expected >= 0.0"),
    ({"radio": {"corruption": float("nan")}},
     "twin.radio.corruption = nan: expected a finite number"),
    ({"radio": {"latency_s": -0.01}}, "twin.radio.latency_s = -0.01: expected >= 0.0"),
    ({"radio": {"latency_s": 11}}, "twin.radio.latency_s = 11.0: expected <= 10.0"),
    ({"radio": {"command_timeout_s": -1}},
     "twin.radio.command_timeout_s = -1.0: expected >= 0.0"),
    ({"radio": {"command_timeout_s": True}},
     "twin.radio.command_timeout_s = True: expected a number"),
    ({"radio": {"drop": 0.1}},
     f"unknown key twin.radio.drop; valid keys of twin.radio: {RADIO_KEYS}"),
    ({"silent": {"robot": "robot_1"}},
     "twin.silent = {'robot': 'robot_1'}: expected a list of mappings"),
    ({"silent": [{"robot": "robot_1", "for_s": 2}]},
     "unknown key twin.silent[0].for_s; valid keys of twin.silent[0]: from_s, robot"),
    ({"silent": [{"robot": "robot_1"}, {"robot": "robot_2", "from_s": -2}]},
     "twin.silent[1].from_s = -2.0: expected >= 0.0"),
])
def test_bad_radio_and_silent_sections_are_refused_naming_the_key(data, message):
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        load_twin_config(data)


def test_radio_and_silent_sections_read_back(tmp_path):
    path = tmp_path / "twin.yaml"
    path.write_text("radio: {loss: 0.1, corruption: 0.02, latency_s: 0.015, "
                    "command_timeout_s: 0}\nsilent: [{robot: robot_3, from_s: 8}]\n",
                    encoding="utf-8")
    config = read_twin_config(path)
    assert config.radio == RadioSettings(loss=0.1, corruption=0.02, latency_s=0.015,
                                         command_timeout_s=0.0)
    assert config.silent == (Silent(robot="robot_3", from_s=8.0),)
    assert load_twin_config({"radio": {"loss": 1, "corruption": 0}}).radio == RadioSettings(
        loss=1.0, corruption=0.0)
    assert read_twin_config(None).radio == RadioSettings(loss=0.0, corruption=0.0,
                                                         latency_s=0.0, command_timeout_s=0.6)
