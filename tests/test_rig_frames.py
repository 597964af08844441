"""Radio frames and the bridge logic, checked against the rig's byte layout packed by hand."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from colcos_interfaces_py.errors import ConfigError
from colcos_rig import bridge, frames
from colcos_rig.errors import FrameError


def wire_telemetry(robot_id: int, colour: dict[str, tuple[int, int, int]],
                   ir_on=(0, 0, 0), ir_off=(0, 0, 0), trailer=b"\xfe\x01") -> bytes:
    """A telemetry frame packed straight from the facts table (offsets 0 .. 95)."""
    payload = bytearray(96)
    struct.pack_into("<BIBB", payload, 0, robot_id, 123456, 87, 3)
    struct.pack_into("<3h", payload, 7, -100, 5, -7)
    struct.pack_into("<3H", payload, 13, *ir_on)
    struct.pack_into("<3H", payload, 19, *ir_off)
    struct.pack_into("<2H", payload, 25, 11, 22)
    for name, offset in (("front", 29), ("back", 35), ("left", 41), ("right", 47)):
        struct.pack_into("<3H", payload, offset, *colour[name])
    struct.pack_into("<9f", payload, 53, *[0.5 * i for i in range(9)])
    return b"\x01\xfe" + bytes(payload) + trailer


COLOUR = {"front": (100, 200, 300), "back": (4000, 5000, 6000), "left": (7, 8, 9),
          "right": (65535, 65535, 65535)}


def test_telemetry_fields_land_at_the_documented_offsets():
    t = frames.decode_telemetry(wire_telemetry(5, COLOUR, (10, 20, 30), (1, 2, 3))[2:-2])
    assert (t.robot_id, t.system_time, t.battery_voltage, t.battery_current) == (5, 123456, 87, 3)
    assert t.attitude == (-100, 5, -7)
    assert (t.ir_on, t.ir_off, t.proximity) == ((10, 20, 30), (1, 2, 3), (11, 22))
    assert t.colour == (COLOUR["front"], COLOUR["back"], COLOUR["left"], COLOUR["right"])
    assert t.floats == tuple(0.5 * i for i in range(9))
    # Contract order Y+, X+, Y-, X- = left, front, right, back; clear = R+G+B, saturating.
    assert t.sensor_counts().tolist() == [[7, 8, 9, 24], [100, 200, 300, 600],
                                          [65535, 65535, 65535, 65535],
                                          [4000, 5000, 6000, 15000]]
    assert frames.encode_telemetry(t) == wire_telemetry(5, COLOUR, (10, 20, 30), (1, 2, 3))


def test_command_frames_byte_for_byte():
    data = frames.wheel_speeds(7, 2 ** 32 + 5, 1.5, -2.25)
    assert data == (b"\x01\xfe" + bytes([7]) + struct.pack("<I", 5) + b"MWS"
                    + struct.pack("<2f", 1.5, -2.25) + bytes(32 - 16) + b"\xfe\x01")
    assert len(data) == 36
    dr = frames.request_telemetry(200, 9, 1)
    assert dr == b"\x01\xfe\xc8" + struct.pack("<I", 9) + b"DR\x01" + bytes(24) + b"\xfe\x01"
    cmd = frames.decode_command(dr)
    assert (cmd.robot_id, cmd.time_ms, cmd.opcode) == (200, 9, frames.Opcode.REQUEST_TELEMETRY)
    with pytest.raises(FrameError, match=r"left wheel speed nan rad/s: expected a finite"):
        frames.wheel_speeds(1, 0, math.nan, 0.0)
    with pytest.raises(FrameError, match=r"robot ID 256: expected an integer 0 \.\. 255"):
        frames.wheel_speeds(256, 0, 0.0, 0.0)
    with pytest.raises(FrameError, match=r"command DWD with 28 argument bytes is 36 bytes"):
        frames.encode_command(1, 0, frames.Opcode.WRITE_DATA, bytes(28))


def test_parser_counts_and_skips_malformed_frames_in_any_chunking():
    good1 = wire_telemetry(1, COLOUR)
    good2 = wire_telemetry(2, COLOUR)
    bad_trailer = wire_telemetry(3, COLOUR, trailer=b"\xfe\x02")
    short = good1[:60] + b"\xfe\x01"
    stream = b"\x00\x07" + good1 + bad_trailer + short + good2 + good1
    for chunk in (1, 7, 100, len(stream)):
        parser = frames.FrameParser()
        payloads = []
        for i in range(0, len(stream), chunk):
            payloads += parser.feed(stream[i:i + chunk])
        assert [frames.decode_telemetry(p).robot_id for p in payloads] == [1, 2, 1]
        assert (parser.counts["frames"], parser.counts["bad_trailer"],
                parser.counts["short_frame"]) == (3, 1, 1)
        # The junk before the first header and the bad frame's bytes after its header.
        assert parser.counts["skipped_bytes"] == 2 + 99


def test_bridge_readings_unknown_ids_and_ranges():
    config = bridge.load_config({"robots": {"robot_1": 4, "robot_2": 9},
                                 "proximity": {"ref_counts": 400.0, "ref_m": 0.02}})
    b = bridge.Bridge(config)
    # Left IR 100 counts over ambient -> 0.04 m; middle none; right 1600 -> 0.01 m.
    data = (wire_telemetry(9, COLOUR, ir_on=(150, 10, 1700), ir_off=(50, 10, 100))
            + wire_telemetry(33, COLOUR))
    readings = b.receive(data)
    assert [r.robot for r in readings] == ["robot_2"]
    # Beams at -40, 0, +40 deg: right, middle, left.
    assert readings[0].ranges.tolist() == [0.01, math.inf, 0.04]
    assert (b.counts["unknown_id"], dict(b.unknown_ids)) == (1, {33: 1})
    assert b.status()["unknown_ids"] == "33"
    assert frames.decode_command(b.command("robot_1", 2.0, -1.0, 1)).floats(2) == (2.0, -1.0)
    # Beyond the limit the motors saturate: the frame carries the limit.
    assert frames.decode_command(b.command("robot_1", 0.0, 11.0, 1)).floats(2) == (0.0, 10.0)
    with pytest.raises(FrameError, match=r"robot_1 right wheel speed nan rad/s: expected "
                                         r"finite$"):
        b.command("robot_1", 0.0, math.nan, 1)
    assert [frames.decode_command(b.poll(3)[i:i + 36]).robot_id for i in (0, 36)] == [4, 9]


def test_proximity_beyond_range_is_inf():
    model = bridge.ProximityModel(ref_counts=1000.0, ref_m=0.02)
    # 0.05 m (range_max) at 160 counts; fewer counts are farther.
    out = model.ranges(np.array([160.0, 159.0, 0.0]), bridge.DEFAULT_SPEC)
    assert out[0] == pytest.approx(0.05, abs=1e-15) and out[1:].tolist() == [math.inf] * 2


@pytest.mark.parametrize("robots, message", [
    ({}, "bridge serves no robots"),
    ({"robot_1": 200}, r"robots.robot_1 = 200: expected a radio ID 0 .. 255 other than 200"),
    ({"robot_1": 3, "robot_2": 3}, r"robot_2=3 repeats a name or an ID"),
    ({"robo_1": 3}, r"robot name 'robo_1' is not of the form robot_<n>"),
])
def test_bad_robot_maps_are_refused(robots, message):
    with pytest.raises(ConfigError, match=message):
        bridge.load_config({"robots": robots})


def test_unknown_keys_and_assignments_are_refused():
    with pytest.raises(ConfigError, match=r"unknown key bridge.baudrate; valid keys"):
        bridge.load_config({"baudrate": 9600, "robots": {"robot_1": 1}})
    with pytest.raises(ConfigError, match=r"robot assignment 'robot_1:7': expected "
                                          r"robot_<n>=<radio id>"):
        bridge.parse_assignment("robot_1:7")


@pytest.mark.parametrize("text", ["robot_0=7", "/robot_1=7", "robot_1=", "=7", "robot_1=x",
                                  "robot_1=-7", "robot_1=7=8", "robot_1=٧",
                                  "robot_1\n=7"])
def test_an_assignment_needs_a_robot_name_and_a_decimal_id(text: str) -> None:
    with pytest.raises(ConfigError, match=r"expected robot_<n>=<radio id>"):
        bridge.parse_assignment(text)


def test_an_assignment_names_the_robot_and_its_id() -> None:
    assert bridge.parse_assignment(" robot_12=007 ") == ("robot_12", 7)


def test_the_trial_gate_opens_only_while_the_trial_runs():
    gate = bridge.TrialGate(follow=True)
    assert not gate.open  # no status yet
    assert gate.update("waiting") is False and not gate.open
    assert gate.update("running") is False and gate.open
    assert gate.update("running") is False and gate.open
    assert gate.update("finished") is True and not gate.open  # ended: stop the robots once
    assert gate.update("finished") is False and not gate.open
    assert gate.update("running") is False and gate.open  # a new trial
    assert gate.update("") is True and not gate.open  # a status without a state ends it
    free = bridge.TrialGate(follow=False)
    assert free.open
    for state in ("", "waiting", "running", "finished"):
        assert free.update(state) is False and free.open


def test_follow_trial_is_on_unless_configured_off():
    assert bridge.load_config({"robots": {"robot_1": 4}}).settings.follow_trial is True
    off = bridge.load_config({"robots": {"robot_1": 4}, "follow_trial": False})
    assert off.settings.follow_trial is False
    with pytest.raises(ConfigError, match="follow_trial"):
        bridge.load_config({"robots": {"robot_1": 4}, "follow_trial": "yes"})


def test_rig_logic_modules_do_not_import_rclpy():
    import subprocess
    import sys
    modules = ["colcos_rig.frames", "colcos_rig.bridge", "colcos_rig.rig_config",
               "colcos_rig.markers", "colcos_rig.detection", "colcos_rig.calibration",
               "colcos_rig.tracker", "colcos_rig.synthetic", "colcos_rig.screen_out"]
    code = (f"import sys\nfor m in {modules!r}: __import__(m)\n"
            "print(sorted(k for k in sys.modules if k.split('.')[0] == 'rclpy'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"


def test_rig_modules_do_not_import_the_arena():
    import pkgutil
    import subprocess
    import sys

    import colcos_rig
    modules = [f"colcos_rig.{m.name}" for m in pkgutil.iter_modules(colcos_rig.__path__)]
    code = (f"import sys\nfor m in {modules!r}: __import__(m)\n"
            "print(sorted(k for k in sys.modules if k.split('.')[0] == 'colcos_arena'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"
