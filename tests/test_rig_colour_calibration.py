"""The serial bridge's colour calibration: a robot's raw counts -> the contract's counts."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.spec import DEFAULT_SPEC, RobotSpec
from colcos_rig import bridge, frames

RAW = ((1000 + 256 * 10, 64 * 20, 50 + 100 * 3),  # front: levels 10, 20, 3 over dark
       (999, 1, 51),  # back: below dark (0), 1 * 128 / 64 = 2, 1 * 128 / 100 = 1.28 -> 1
       (65535, 65535, 65535),  # left: 64535 / 2 = 32267.5 -> 32268 (to even); G, B clipped
       (1003, 0, 50))  # right: 3 * 128 / 256 = 1.5 -> 2 (to even), 0, 0


def telemetry(colour: tuple[tuple[int, int, int], ...]) -> bytes:
    return frames.encode_telemetry(frames.Telemetry(robot_id=4, colour=colour))


def test_without_a_calibration_the_raw_counts_pass_unchanged() -> None:
    config = bridge.load_config({"robots": {"robot_1": 4}})
    assert config.settings.colour == bridge.ColourCalibration()
    assert config.settings.colour.identity
    (reading,) = bridge.Bridge(config).receive(telemetry(RAW))
    # Contract order Y+, X+, Y-, X- = left, front, right, back; clear = R+G+B, saturating.
    assert reading.counts.tolist() == [[65535, 65535, 65535, 65535],
                                       [3560, 1280, 350, 5190],
                                       [1003, 0, 50, 1053],
                                       [999, 1, 51, 1051]]


def test_gain_and_dark_map_raw_counts_to_levels_times_counts_per_level() -> None:
    config = bridge.load_config({"robots": {"robot_1": 4},
                                 "colour": {"gain": [256, 64, 100], "dark": [1000, 0, 50]}})
    assert config.settings.colour == bridge.ColourCalibration(gain=(256.0, 64.0, 100.0),
                                                              dark=(1000.0, 0.0, 50.0))
    (reading,) = bridge.Bridge(config).receive(telemetry(RAW))
    assert reading.counts.dtype == np.uint16
    assert reading.counts.tolist() == [[32268, 65535, 65535, 65535],
                                       [1280, 2560, 384, 4224],
                                       [2, 0, 0, 2],
                                       [0, 2, 1, 3]]
    # The telemetry itself stays raw (as the robot sent it).
    assert reading.telemetry.colour == RAW


def test_dark_alone_and_another_counts_per_level() -> None:
    calibration = bridge.ColourCalibration(dark=(10.0, 20.0, 30.0))
    assert not calibration.identity
    raw = np.array([[138, 20, 0]])
    assert calibration.contract_counts(raw, DEFAULT_SPEC).tolist() == [[128, 0, 0]]
    spec = RobotSpec(counts_per_level=100.0)
    scaled = bridge.ColourCalibration(gain=(200.0, 50.0, 100.0))
    assert scaled.contract_counts(np.array([[400, 400, 400]]), spec).tolist() == [[200, 800,
                                                                                    400]]


@pytest.mark.parametrize("colour, message", [
    ({"gain": [0, 1, 1]}, r"bridge\.colour\.gain\[0\] = 0\.0: expected > 0\.0"),
    ({"gain": [128, 128]}, r"bridge\.colour\.gain = \[128, 128\]: expected a list of 3"),
    ({"dark": [0, -1, 0]}, r"bridge\.colour\.dark\[1\] = -1\.0: expected >= 0\.0"),
    ({"offset": [0, 0, 0]}, r"unknown key bridge\.colour\.offset; valid keys of "
                            r"bridge\.colour: dark, gain"),
])
def test_bad_calibrations_are_refused(colour: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        bridge.load_config({"robots": {"robot_1": 4}, "colour": colour})


def test_the_bridge_yaml_file_carries_the_calibration(tmp_path: Path) -> None:
    from colcos_rig.serial_node import build_config

    path = tmp_path / "bridge.yaml"
    path.write_text("port: /dev/null\nrobots: {robot_1: 4}\n"
                    "colour: {gain: [256, 64, 100], dark: [1000, 0, 50]}\n", encoding="utf-8")
    args = argparse.Namespace(config=path, port=None, baud=None, poll_rate_hz=None,
                              status_period_s=None, robot=None, no_follow_trial=False)
    settings = build_config(args).settings
    assert settings.colour == bridge.ColourCalibration(
        gain=(256.0, 64.0, 100.0), dark=(1000.0, 0.0, 50.0))
    assert settings.follow_trial is True
    args.no_follow_trial = True
    assert build_config(args).settings.follow_trial is False
