"""The twin's radio: the robots' firmware behind one dongle, against the serial bridge's own
frames and decoding, with seeded impairments."""

from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np
import pytest

from colcos_rig import bridge, frames
from colcos_twin.config import RadioSettings, Silent
from colcos_twin.errors import TwinConfigError
from colcos_twin.radio import RadioTwin

IDS = {"robot_1": 4, "robot_2": 9}
CONFIG = bridge.load_config({"robots": IDS})
COLOUR = {"robot_1": ((100, 200, 300), (4000, 5000, 6000), (7, 8, 9), (10, 11, 12)),
          "robot_2": ((1, 2, 3), (4, 5, 6), (7, 8, 9), (128, 256, 384))}
# Reflections (on - off) 1000, 0, 250 counts: left 2 cm, middle nothing, right 4 cm.
IR_ON, IR_OFF = (1040, 40, 290), (40, 40, 40)


def make(robot: str) -> frames.Telemetry:
    return frames.Telemetry(robot_id=0, system_time=5, colour=COLOUR[robot], ir_on=IR_ON,
                            ir_off=IR_OFF)


def radio(silent: tuple[Silent, ...] = (), seed: int = 1, **settings: float) -> RadioTwin:
    return RadioTwin(IDS, RadioSettings(**settings), silent, np.random.default_rng(seed))


def test_a_request_gets_one_frame_that_the_bridge_decodes() -> None:
    twin = radio()
    pc = bridge.Bridge(CONFIG)
    twin.receive(frames.request_telemetry(4, 0, 1), 0.0)
    data = twin.due(0.0, make)
    assert len(data) == frames.TELEMETRY_FRAME_LEN
    assert twin.due(0.0, make) == b""
    (reading,) = pc.receive(data)
    assert reading.robot == "robot_1" and reading.telemetry.robot_id == 4
    # Contract order Y+, X+, Y-, X- = left, front, right, back.
    assert reading.counts.tolist() == [[7, 8, 9, 24], [100, 200, 300, 600],
                                       [10, 11, 12, 33], [4000, 5000, 6000, 15000]]
    # Beams -40, 0, +40 deg = right, middle, left.
    assert reading.ranges.tolist() == [0.04, math.inf, 0.02]
    # The bridge's poll: one request each, answered in ID order.
    twin.receive(pc.poll(1), 0.5)
    assert [r.robot for r in pc.receive(twin.due(0.5, make))] == ["robot_1", "robot_2"]
    status = twin.status()
    assert (status["requests robot_1"], status["requests robot_2"]) == (2, 1)
    assert (status["telemetry robot_1"], status["to_pc sent"], status["to_robot frames"]) \
        == (2, 3, 3)


def test_wheel_speeds_are_the_frames_floats() -> None:
    twin = radio()
    pc = bridge.Bridge(CONFIG)
    twin.receive(pc.command("robot_2", 1.5, -2.25, 7) + pc.command("robot_1", 0.1, 3.0, 7),
                 0.0)
    assert twin.wheels("robot_2") == (1.5, -2.25)
    assert twin.wheels("robot_1") == (float(np.float32(0.1)), 3.0)  # f32 on the wire
    assert (twin.commands("robot_1"), twin.commands("robot_2")) == (1, 1)
    twin.receive(pc.command("robot_2", 0.0, 0.0, 8), 0.1)
    assert twin.wheels("robot_2") == (0.0, 0.0) and twin.commands("robot_2") == 2


def test_all_lost_reaches_nothing_and_none_lost_everything() -> None:
    pc = bridge.Bridge(CONFIG)
    stream = b"".join(pc.poll(k) + pc.command("robot_1", 1.0, 1.0, k) for k in range(20))
    lossy = radio(loss=1.0)
    lossy.receive(stream, 0.0)
    assert lossy.due(0.0, make) == b""
    assert lossy.wheels("robot_1") == (0.0, 0.0)
    status = lossy.status()
    assert (status["to_robot frames"], status["to_robot lost"], status["requests robot_1"],
            status["commands robot_1"]) == (60, 60, 0, 0)
    clean = radio(loss=0.0)
    clean.receive(stream, 0.0)
    readings = pc.receive(clean.due(0.0, make))
    assert [r.robot for r in readings] == ["robot_1", "robot_2"] * 20
    status = clean.status()
    assert (status["to_robot lost"], status["commands robot_1"], status["to_pc frames"],
            status["to_pc lost"], status["to_pc sent"]) == (0, 20, 40, 0, 40)


def test_a_lossy_link_loses_frames_each_way_as_drawn() -> None:
    twin = radio(seed=3, loss=0.25)
    pc = bridge.Bridge(CONFIG)
    twin.receive(b"".join(pc.poll(k) for k in range(100)), 0.0)
    readings = pc.receive(twin.due(0.0, make))
    s = twin.status()
    requests = s["requests robot_1"] + s["requests robot_2"]
    assert s["to_robot lost"] + requests == 200
    assert s["to_pc frames"] == requests and len(readings) == requests - s["to_pc lost"]
    # Seed 3: the exact draws.
    assert (s["to_robot lost"], s["to_pc lost"], len(readings)) == (49, 43, 108)


def test_corrupted_telemetry_is_caught_by_the_bridge_only_in_its_framing() -> None:
    twin = radio(seed=5)
    pc = bridge.Bridge(CONFIG)
    twin.receive(b"".join(pc.poll(k) for k in range(100)), 0.0)
    twin.settings = RadioSettings(corruption=1.0)  # from now on: the replies
    readings = pc.receive(twin.due(0.0, make))
    s = twin.status()
    assert s["to_pc corrupted"] == s["to_pc sent"] == 200
    framing = s["to_pc corrupted_framing"]
    # A changed header or trailer byte: the bridge drops the frame (and resynchronises on
    # the next header). A changed payload byte: the frame is taken as sent (no checksum),
    # unless the robot ID became one this bridge does not serve.
    bad = pc.status()
    assert (framing, int(bad["bad_trailer"]), int(bad["unknown_id"]), len(readings)) \
        == (14, 6, 2, 184)
    assert len(readings) == 200 - framing - int(bad["unknown_id"])
    sent = {robot: bridge.Bridge(CONFIG).receive(frames.encode_telemetry(
        dataclasses.replace(make(robot), robot_id=rid)))[0] for robot, rid in IDS.items()}
    changed = sum(not (np.array_equal(r.counts, sent[r.robot].counts)
                       and np.array_equal(r.ranges, sent[r.robot].ranges)) for r in readings)
    # 64 readings carry a changed colour count or range, passed on as true (36 of the 96
    # payload bytes are colour and IR); the other corrupted payloads changed what readings
    # do not use (robot time, attitude, floats, ...).
    assert changed == 64


def test_corrupted_commands_are_counted_by_what_they_became() -> None:
    twin = radio(seed=2, corruption=1.0)
    pc = bridge.Bridge(CONFIG)
    twin.receive(b"".join(pc.command("robot_1", 1.0, -1.0, k) for k in range(200)), 0.0)
    s = twin.status()
    assert s["to_robot corrupted"] == 200
    # Undecodable: framing or opcode bytes changed; unknown: the ID changed (to 9 it is
    # robot_2's command); the rest are taken, maybe with changed speeds.
    outcome = (s["to_robot undecodable"], s["to_robot unknown_id"], s["to_robot bad_args"],
               s["commands robot_1"], s["commands robot_2"])
    assert sum(outcome) == 200
    assert outcome == (37, 13, 0, 150, 0)
    assert s["to_robot corrupted_framing"] <= s["to_robot undecodable"]


def test_latency_holds_every_frame_until_its_time() -> None:
    twin = radio(latency_s=0.05)
    pc = bridge.Bridge(CONFIG)
    twin.receive(pc.command("robot_1", 2.0, 2.0, 0) + frames.request_telemetry(9, 0, 1), 1.0)
    twin.advance(1.0499)
    assert twin.wheels("robot_1") == (0.0, 0.0) and twin.status()["requests robot_2"] == 0
    twin.advance(1.0 + 0.05)
    assert twin.wheels("robot_1") == (2.0, 2.0) and twin.status()["requests robot_2"] == 1
    assert twin.due(1.0 + 0.05 + 0.0499, make) == b""
    (reading,) = pc.receive(twin.due(1.0 + 0.05 + 0.05, make))
    assert reading.robot == "robot_2"


def test_a_silent_robot_neither_answers_nor_takes_commands() -> None:
    twin = radio(silent=(Silent(robot="robot_2", from_s=2.0),), latency_s=0.1)
    pc = bridge.Bridge(CONFIG)
    twin.receive(pc.command("robot_2", 1.0, 1.0, 0) + pc.poll(0), 1.8)  # arrive at 1.9
    twin.receive(pc.poll(1), 1.85)  # arrives at 1.95: answered, the replies arrive at 2.05
    twin.receive(pc.command("robot_2", 5.0, 5.0, 2) + pc.poll(2), 1.95)  # at 2.05: silent
    assert twin.silent("robot_2", 1.99) is False and twin.silent("robot_2", 2.0) is True
    assert twin.due(1.99, make) == b""
    assert [r.robot for r in pc.receive(twin.due(2.0, make))] == ["robot_1", "robot_2"]
    assert [r.robot for r in pc.receive(twin.due(2.3, make))] == ["robot_1", "robot_2",
                                                                  "robot_1"]
    s = twin.status()
    assert (s["to_robot silent"], s["commands robot_2"], s["requests robot_2"]) == (2, 1, 2)
    assert twin.wheels("robot_2") == (1.0, 1.0)
    twin.advance(1.9 + 0.6)  # its watchdog still runs: no MWS since 1.9
    assert twin.wheels("robot_2") == (0.0, 0.0) and twin.status()["stops robot_2"] == 1


def test_a_robot_is_requested_from_its_first_telemetry_request() -> None:
    twin = radio()
    pc = bridge.Bridge(CONFIG)
    twin.receive(pc.command("robot_1", 1.0, 1.0, 0), 0.0)
    assert (twin.requested("robot_1"), twin.requested("robot_2")) == (False, False)
    twin.receive(frames.request_telemetry(4, 0, 1), 0.1)  # robot_1's radio ID is 4
    assert (twin.requested("robot_1"), twin.requested("robot_2")) == (True, False)


def test_silence_counts_from_when_the_faults_start() -> None:
    twin = RadioTwin(IDS, RadioSettings(), (Silent(robot="robot_2", from_s=2.0),),
                     np.random.default_rng(0), faults_from_s=math.inf)
    assert twin.silent("robot_2", 1e6) is False  # not before the faults start
    twin.start_faults(10.0)
    assert (twin.silent("robot_2", 11.99), twin.silent("robot_2", 12.0),
            twin.silent("robot_1", 1e6)) == (False, True, False)


def test_broadcast_reaches_every_robot() -> None:
    twin = radio(silent=(Silent(robot="robot_1", from_s=10.0),))
    pc = bridge.Bridge(CONFIG)
    twin.receive(frames.wheel_speeds(200, 0, 0.5, -0.5)
                 + frames.request_telemetry(200, 0, 2), 0.0)
    assert twin.wheels("robot_1") == twin.wheels("robot_2") == (0.5, -0.5)
    assert [r.robot for r in pc.receive(twin.due(0.0, make))] == ["robot_1"] * 2 \
        + ["robot_2"] * 2
    twin.receive(pc.stop_all(1) + frames.wheel_speeds(200, 2, 3.0, 3.0), 10.0)
    assert twin.wheels("robot_1") == (0.0, 0.0) and twin.wheels("robot_2") == (3.0, 3.0)
    assert twin.status()["to_robot silent"] == 2


def test_garbage_malformed_frames_and_other_opcodes_are_counted_never_fatal() -> None:
    twin = radio()
    good = frames.wheel_speeds(4, 0, 1.0, 2.0)
    nan = frames.encode_command(9, 0, frames.Opcode.WHEEL_SPEEDS,
                                struct.pack("<2f", math.nan, 0.0))
    stream = (b"\x00\x07junk" + good
              + good[:-2] + b"\xfe\x02"  # bad trailer
              + good[:20] + b"\xfe\x01"  # short: cut by the next header
              + frames.encode_command(4, 0, frames.Opcode.FORWARD, struct.pack("<f", 3.0))
              + frames.request_telemetry(33, 0, 1)  # unknown ID
              + frames.encode_command(4, 0, frames.Opcode.REQUEST_TELEMETRY, b"\x00")  # DR 0
              + nan
              + frames.frame(bytes([4, 0, 0, 0, 0]) + b"XYZ".ljust(27, b"\x00")))  # opcode
    for chunk in (1, 5, len(stream)):
        twin = radio()
        for i in range(0, len(stream), chunk):
            twin.receive(stream[i:i + chunk], 0.0)
        s = twin.status()
        assert (s["to_robot frames"], s["to_robot bad_trailer"], s["to_robot short_frame"],
                s["to_robot skipped_bytes"]) == (6, 1, 1, 6 + 35)
        assert (s["to_robot other_opcode"], s["to_robot unknown_id"], s["to_robot bad_args"],
                s["to_robot undecodable"]) == (1, 1, 2, 1)
        assert twin.wheels("robot_1") == (1.0, 2.0) and twin.wheels("robot_2") == (0.0, 0.0)
        assert twin.due(0.0, make) == b""


def test_the_watchdog_stops_a_robot_without_commands() -> None:
    pc = bridge.Bridge(CONFIG)
    twin = radio()  # command_timeout_s 0.6
    for k in range(5):  # commands every 0.2 s keep it going
        twin.receive(pc.command("robot_1", 1.0, 1.0, k), 0.2 * k)
    twin.advance(0.8 + 0.5999)
    assert twin.wheels("robot_1") == (1.0, 1.0)
    twin.advance(0.8 + 0.6)
    assert twin.wheels("robot_1") == (0.0, 0.0)
    assert twin.status()["stops robot_1"] == 1 and twin.commands("robot_1") == 5
    # A command arriving after the deadline, delivered in the same call: stopped in between.
    delayed = radio(latency_s=0.5)
    delayed.receive(pc.command("robot_1", 1.0, 1.0, 0), 0.0)  # arrives at 0.5
    delayed.receive(pc.command("robot_1", 2.0, 2.0, 1), 0.7)  # arrives at 1.2
    delayed.advance(1.2)
    assert delayed.wheels("robot_1") == (2.0, 2.0) and delayed.status()["stops robot_1"] == 1
    never = radio(command_timeout_s=0.0)
    never.receive(pc.command("robot_1", 1.0, 1.0, 0), 0.0)
    never.advance(1e6)
    assert never.wheels("robot_1") == (1.0, 1.0)


@pytest.mark.parametrize("ids, silent, message", [
    ({"robot_1": 200}, (), r"radio ID robot_1=200: expected 0 \.\. 255, not 200"),
    ({"robot_1": 3, "robot_2": 3}, (), r"radio ID robot_2=3: expected .* once each"),
    (IDS, (Silent(robot="robot_7"),), r"silent robot 'robot_7' is not on this radio "
                                      r"\(robot_1, robot_2\)"),
])
def test_bad_radios_are_refused(ids: dict[str, int], silent: tuple[Silent, ...],
                                message: str) -> None:
    with pytest.raises(TwinConfigError, match=message):
        RadioTwin(ids, RadioSettings(), silent, np.random.default_rng(0))
