"""The twin's light: the displayed frame under the colour sensors, IR reflections, and both
through the serial bridge's decoding back to the contract's counts and ranges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colcos_arena.trial import Simulation
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.world import ArenaConfig, load
from colcos_rig import bridge, frames
from colcos_rig.bridge import ProximityModel
from colcos_twin import light
from colcos_twin.config import SensorSettings
from colcos_twin.errors import TwinError

ARENA = ArenaConfig()  # 1.43 x 0.80 m, 1920 x 1080 px
MODEL = ProximityModel()  # 1000 counts at 0.02 m


def coded_frame() -> np.ndarray:
    """Each pixel names itself: R = column % 256, G = row % 256, B = 16 * (column // 256) +
    row // 256."""
    rows, cols = np.mgrid[0:ARENA.pixels_y, 0:ARENA.pixels_x]
    return np.stack([cols % 256, rows % 256, 16 * (cols // 256) + rows // 256],
                    axis=-1).astype(np.uint8)


def pixel(rgb: np.ndarray) -> tuple[int, int]:
    r, g, b = (int(v) for v in rgb)
    return 256 * (b % 16) + g, 256 * (b // 16) + r  # row, column


def test_each_sensor_reads_the_pixel_under_its_point() -> None:
    poses = np.array([[0.5, 0.41, 0.0], [1.0, 0.2, math.pi / 2]])
    levels = light.screen_levels(coded_frame(), poses, DEFAULT_SPEC, ARENA)
    assert levels.shape == (2, 4, 3) and levels.dtype == np.float64
    # Sensors Y+, X+, Y-, X- 1.5 cm from the centre; column = floor(x / (1.43 / 1920)),
    # row = floor((0.8 - y) / (0.8 / 1080)): y 0.425 -> row 506.25, x 0.515 -> column 691.47.
    assert [pixel(s) for s in levels[0]] == [(506, 671), (526, 691), (546, 671), (526, 651)]
    # Heading +90 deg: Y+ (left) points to -x, X+ (front) to +y.
    assert [pixel(s) for s in levels[1]] == [(810, 1322), (789, 1342), (810, 1362),
                                             (830, 1342)]


def test_default_sensors_read_what_the_arena_senses_on_its_own_image() -> None:
    config = load(None, {"robots.count": 6})
    sim = Simulation(config, [3], DEFAULT_SPEC)
    goals = sim.goals[0]
    # Robots on the goals and beside them, one released (red on the screen).
    sim.poses[0, :4, :2] = goals[:4] + np.array([[0.0, 0.0], [0.01, 0.0], [0.0, -0.02],
                                                 [0.03, 0.01]])
    assert sim.release(0, 0) is None  # released
    counts, _ = sim.readings()
    frame = sim.image()
    twin = light.Light(DEFAULT_SPEC, config.arena, SensorSettings(), np.random.default_rng(0))
    sensed = twin.sense(frame, sim.poses[0])
    assert sensed.colour.dtype == np.uint16
    np.testing.assert_array_equal(sensed.colour, counts[0, :, :, :3])
    assert sensed.colour[..., 0].max() > 0 and sensed.colour[..., 2].max() > 20000


def test_the_response_is_gain_times_level_plus_dark_rounded_and_clipped() -> None:
    settings = SensorSettings(gain=(100.0, 200.5, 256.0), dark=(10.0, 20.0, 30000.0))
    levels = np.array([[[0.0, 1.0, 255.0], [3.0, 0.0, 10.0]]])
    raw = light.colour_counts(levels, settings, np.random.default_rng(0))
    assert raw.dtype == np.uint16
    # 20 + 200.5 = 220.5 -> 220 (to even); 30000 + 256 * 255 -> 65535.
    assert raw.tolist() == [[[10, 220, 65535], [310, 20, 32560]]]


def test_noise_comes_from_the_given_generator() -> None:
    settings = SensorSettings(gain=(128.0, 128.0, 128.0), dark=(500.0, 500.0, 500.0),
                              noise_counts=50.0)
    levels = np.full((200, 4, 3), 100.0)
    raw = light.colour_counts(levels, settings, np.random.default_rng(7))
    expected = np.rint(12800.0 + 500.0 + np.random.default_rng(7).normal(0.0, 50.0,
                                                                          levels.shape))
    assert raw.tolist() == expected.astype(np.uint16).tolist()
    again = light.colour_counts(levels, settings, np.random.default_rng(7))
    assert np.array_equal(raw, again)
    assert abs(raw.mean() - 13300.0) < 5.0 and 45.0 < raw.std() < 55.0


def test_ir_counts_are_ambient_plus_the_inverse_square_reflection() -> None:
    # Beams -40, 0, +40 deg = right, middle, left; the wire's order is left, middle, right.
    ranges = np.array([[0.02, 0.04, math.inf], [0.05, 0.0, 0.01]])
    on, off = light.ir_counts(ranges, 40, MODEL)
    assert on.dtype == off.dtype == np.uint16
    assert on.tolist() == [[40, 290, 1040], [4040, 65535, 200]]
    assert off.tolist() == [[40, 40, 40], [40, 40, 40]]


def _through_the_bridge(sensed: light.Sensed, config: bridge.BridgeConfig
                        ) -> list[bridge.Reading]:
    ids = dict(config.robots)
    data = b"".join(frames.encode_telemetry(sensed.telemetry(i, ids[f"robot_{i + 1}"], 77))
                    for i in range(sensed.colour.shape[0]))
    return bridge.Bridge(config).receive(data)


def test_ir_ranges_round_trip_through_the_bridge() -> None:
    # Reflections of whole counts come back to 1e-9; others within their rounding.
    exact = MODEL.ref_m * np.sqrt(MODEL.ref_counts / np.array([160.0, 250.0, 1000.0, 4000.0,
                                                                 16000.0, 999.0]))
    rng = np.random.default_rng(3)
    other = rng.uniform(0.003, DEFAULT_SPEC.proximity_range_m, 8)
    ranges = np.concatenate([exact, other, [math.inf]]).reshape(-1, 3)
    n = ranges.shape[0]
    on, off = light.ir_counts(ranges, 40, MODEL)
    sensed = light.Sensed(np.zeros((n, 4, 3), dtype=np.uint16), ranges, on, off)
    config = bridge.load_config({"robots": {f"robot_{i + 1}": 10 + i for i in range(n)}})
    decoded = np.array([r.ranges for r in _through_the_bridge(sensed, config)])
    np.testing.assert_allclose(decoded[:2], ranges[:2], rtol=1e-9, atol=0.0)
    signal = light.reflected_counts(ranges, MODEL)
    assert signal[4, 2] == 0.0 and decoded[4, 2] == math.inf
    # The rest: s rounded to whole counts, by at most 1/2, so d off by at most 1 / (4 s - 2).
    rest = np.isfinite(ranges) & (np.arange(n) >= 2)[:, None]
    error = np.abs(decoded[rest] / ranges[rest] - 1.0)
    assert (error <= 1.0 / (4.0 * signal[rest] - 2.0)).all() and error.max() > 1e-6
    assert np.array_equal(decoded, MODEL.ranges(np.rint(signal), DEFAULT_SPEC))


def test_a_sensing_decodes_to_the_contract_counts_and_ranges() -> None:
    # Robot 1 faces robot 2 with a 2 cm gap; the wall x = 0 is 5 cm from its centre on its
    # left (robot 2's right).
    poses = np.array([[0.05, 0.4, math.pi / 2], [0.05, 0.46, -math.pi / 2]])
    frame = coded_frame()
    settings = SensorSettings(gain=(100.0, 200.0, 64.0), dark=(50.0, 7.0, 0.0))
    twin = light.Light(DEFAULT_SPEC, ARENA, settings, np.random.default_rng(0))
    sensed = twin.sense(frame, poses)
    config = bridge.load_config({"robots": {"robot_1": 4, "robot_2": 9},
                                 "colour": {"gain": [100, 200, 64], "dark": [50, 7, 0]}})
    readings = _through_the_bridge(sensed, config)
    assert [r.robot for r in readings] == ["robot_1", "robot_2"]
    levels = light.screen_levels(frame, poses, DEFAULT_SPEC, ARENA)
    for i, reading in enumerate(readings):
        rgb = levels[i] * DEFAULT_SPEC.counts_per_level
        assert reading.counts[:, :3].tolist() == rgb.tolist()
        assert reading.counts[:, 3].tolist() == rgb.sum(axis=1).tolist()
        assert reading.telemetry.system_time == 77
        assert np.array_equal(reading.ranges[1:2], [0.02])  # the other robot, ahead
    # The left beam (+40 deg) of robot 1, the right one (-40 deg) of robot 2, see the wall
    # along their cone's edge 30 deg off its normal, minus the radius; the middle beams see
    # only each other. s = 1000 (0.02 / r)^2, rounded.
    wall = 0.05 / math.cos(math.radians(30.0)) - 0.02
    np.testing.assert_allclose(sensed.ranges, [[math.inf, 0.02, wall], [wall, 0.02, math.inf]],
                               rtol=1e-15)
    assert sensed.ir_on.tolist() == [[40 + 281, 1040, 40], [40, 1040, 40 + 281]]
    assert round(1000.0 * (0.02 / wall) ** 2) == 281
    assert readings[0].ranges[2] == readings[1].ranges[0] == 0.02 * math.sqrt(1000.0 / 281)
    assert readings[0].ranges[2] == pytest.approx(wall, rel=1e-3)


def test_bad_frames_and_poses_are_refused() -> None:
    twin = light.Light(DEFAULT_SPEC, ARENA, SensorSettings(), np.random.default_rng(0))
    with pytest.raises(TwinError, match=r"displayed frame \(1080, 1920, 4\) uint8: expected "
                                        r"\(1080, 1920, 3\) uint8"):
        twin.sense(np.zeros((1080, 1920, 4), dtype=np.uint8), np.zeros((1, 3)))
    with pytest.raises(TwinError, match=r"displayed frame \(1080, 1920, 3\) float64"):
        twin.sense(np.zeros((1080, 1920, 3)), np.zeros((1, 3)))
    with pytest.raises(TwinError, match=r"poses of shape \(3,\): expected \[N, 3\]"):
        twin.sense(coded_frame(), np.zeros(3))
