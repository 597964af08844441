"""colcos-bag: format (plain modules), recording, signals, recovery, replay, readers."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import BIN, ROOT, Processes, cpu_hogs
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosprobe import _Participant
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from colcos_bag import definitions, losses, reader
from colcos_bag.errors import BagError
from colcos_interfaces_py.qos import INFINITE, Qos
from colcos_bag.metadata_qos import dump_profiles, load_profiles, playback_profile
from colcos_bag.recover import recover
from colcos_bag.writer import BagWriter
from colcos_interfaces_py import codec, names
from colcos_runtime import qos

JAZZY = get_typestore(Stores.ROS2_JAZZY)
SHORT_WORLD = {"robots": {"count": 2}, "trial": {"t_out_s": 6.0, "seed": 3}}
PLAIN_MODULES = ["colcos_bag.definitions", "colcos_bag.metadata_qos", "colcos_bag.writer",
                 "colcos_bag.reader", "colcos_bag.recover", "colcos_bag.selection",
                 "colcos_bag.report", "colcos_bag.losses"]


def joint_state(stamp_ns: int, left: float) -> bytes:
    """CDR of a wheel command, as a publisher puts it on the wire."""
    types = JAZZY.types
    msg = types["sensor_msgs/msg/JointState"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9,
                                                       nanosec=stamp_ns % 10**9),
            frame_id=""),
        name=["left_wheel", "right_wheel"], position=np.array([], dtype=np.float64),
        velocity=np.array([left, -left]), effort=np.array([], dtype=np.float64))
    return bytes(JAZZY.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


class CommandSink(_Participant):
    """Stands in for the arena towards one robot: takes its commands, grants its release."""

    def __init__(self, robot: str, domain: int) -> None:
        super().__init__("command_sink", domain)
        self.raw: list[bytes] = []
        self.sub = self.node.create_subscription(
            JointState, names.robot_topic(robot, names.WHEEL_CMD), self.raw.append,
            qos.COMMAND_QOS, raw=True)
        self.srv = self.node.create_service(
            Trigger, names.robot_topic(robot, names.RELEASE_PHEROMONE), self._on_release)

    def _on_release(self, request: object, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = True, "released"
        return response


# --- plain modules --------------------------------------------------------------------
def test_plain_modules_do_not_import_rclpy():
    code = ("import sys\n"
            f"for m in {PLAIN_MODULES!r}: __import__(m)\n"
            "print(sorted(k for k in sys.modules if k == 'rclpy' or k.startswith('rclpy.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"


def test_definition_is_concatenated_like_rosbag2():
    text = definitions.full_definition("sensor_msgs/msg/JointState")
    sections = text.split("=" * 80 + "\n")
    assert [s.splitlines()[0] for s in sections[1:]] == [
        "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert sections[0] == definitions.msg_text("sensor_msgs/msg/JointState") + "\n"
    assert "float64[] velocity" in sections[0]
    # The hash computed from the installed .msg files is the one ROS 2 Jazzy uses.
    assert definitions.type_hash("sensor_msgs/msg/JointState") == JAZZY.hash_rihs01(
        "sensor_msgs/msg/JointState")
    with pytest.raises(BagError, match="no definition of 'nope_msgs/msg/X'"):
        definitions.full_definition("nope_msgs/msg/X")


def test_qos_profiles_round_trip_as_rosbag2_writes_them():
    offered = (Qos(history="unknown", depth=0, durability="transient_local"),)
    text = dump_profiles(offered)
    assert "history: unknown" in text and "durability: transient_local" in text
    assert f"sec: {INFINITE[0]}" in text and f"nsec: {INFINITE[1]}" in text
    assert load_profiles(text) == offered
    assert load_profiles([offered[0].to_dict()]) == offered
    # Version 8 numbers (rmw enums) read the same way.
    v8 = {**offered[0].to_dict(), "history": 3, "reliability": 1, "durability": 1,
          "liveliness": 1}
    assert load_profiles([v8]) == offered
    assert playback_profile(offered) == Qos(depth=10, durability="transient_local")
    # Reliable and volatile: keep-all, nothing unacknowledged is dropped.
    assert playback_profile((Qos(history="unknown", depth=0),)) == Qos(history="keep_all")
    assert playback_profile(()) == Qos(history="keep_all")


def test_writer_reader_round_trip_and_third_party_readers(tmp_path):
    bag = tmp_path / "bag"
    writer = BagWriter(bag)
    writer.add_topic("/robot_1/wheel_cmd", "sensor_msgs/msg/JointState", [Qos()])
    writer.add_topic("/empty", "std_msgs/msg/String", [])
    data = [joint_state(k * 200_000_000, 0.5 * k) for k in range(20)]
    for k, cdr in enumerate(data):
        writer.write("/robot_1/wheel_cmd", 1_000 + k, cdr)
    writer.close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (meta["version"], meta["storage_identifier"], meta["ros_distro"]) == (9, "mcap",
                                                                               "jazzy")
    assert meta["relative_file_paths"] == ["bag_0.mcap"] and meta["message_count"] == 20
    assert meta["duration"] == {"nanoseconds": 19}
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/empty"]["message_count"] == 0
    wheel = topics["/robot_1/wheel_cmd"]["topic_metadata"]
    assert wheel["offered_qos_profiles"] == [Qos().to_dict()]
    assert wheel["type_description_hash"] == JAZZY.hash_rihs01("sensor_msgs/msg/JointState")
    with (bag / "bag_0.mcap").open("rb") as stream:
        mcap = make_reader(stream)
        assert mcap.get_header().profile == "ros2"
        summary = mcap.get_summary()
        schema = next(s for s in summary.schemas.values()
                      if s.name == "sensor_msgs/msg/JointState")
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == definitions.full_definition("sensor_msgs/msg/JointState")
        channel = next(c for c in summary.channels.values() if c.topic == "/robot_1/wheel_cmd")
        assert channel.message_encoding == "cdr"
        assert load_profiles(channel.metadata["offered_qos_profiles"]) == (Qos(),)
    assert [r.data for r in reader.read_raw(bag)] == data
    decoded = list(reader.read_messages(bag))
    assert [(t, ty, s) for t, ty, s, _ in decoded] == [
        ("/robot_1/wheel_cmd", "sensor_msgs/msg/JointState", 1_000 + k) for k in range(20)]
    assert [m.velocity.tolist() for *_, m in decoded] == [[0.5 * k, -0.5 * k] for k in range(20)]
    assert_third_party_readers_agree(bag)


def assert_third_party_readers_agree(bag: Path) -> int:
    """rosbags AnyReader and mcap-ros2 decode every message; both equal the stored bytes."""
    from mcap_ros2.reader import read_ros2_messages

    raws = list(reader.read_raw(bag))
    with AnyReader([bag], default_typestore=JAZZY) as anyreader:
        ours = [(c.topic, t, anyreader.deserialize(raw, c.msgtype), raw)
                for c, t, raw in anyreader.messages()]
    assert [(t, s) for t, s, *_ in ours] == [(r.topic, r.log_time_ns) for r in raws]
    for (_, _, msg, raw), stored in zip(ours, raws):
        assert bytes(raw) == stored.data
        # Serializing the decoded message again and decoding that gives the same bytes
        # again (the wire's padding bytes are not specified: Fast DDS leaves them unset).
        again = bytes(JAZZY.serialize_cdr(msg, stored.type))
        assert bytes(JAZZY.serialize_cdr(JAZZY.deserialize_cdr(again, stored.type),
                                         stored.type)) == again
        assert abs(len(again) - len(stored.data)) < 4
    foxglove = list(read_ros2_messages(str(bag / reader.bag_info(bag).files[0])))
    assert [(m.channel.topic, m.log_time_ns) for m in foxglove] == [
        (r.topic, r.log_time_ns) for r in raws]
    for m, stored in zip(foxglove, raws):
        if stored.type == "sensor_msgs/msg/JointState":
            assert list(m.ros_msg.velocity) == list(ours[raws.index(stored)][2].velocity)
    return len(raws)


def test_sequence_gaps_count_what_was_missed():
    tally = losses.SequenceTally()
    for seq in (1, 2, 5, 6, 10):  # 3, 4 and 7-9 missed
        tally.take(seq)
    assert (tally.received, tally.count, tally.writers) == (5, 5, 1)
    for seq in (1, 3):  # a restarted publisher numbers from 1 again; 2 missed
        tally.take(seq)
    assert (tally.received, tally.count, tally.writers) == (7, 6, 2)
    tally.take(None)  # a middleware without sequence numbers
    assert tally.count is None


def test_missed_counts_are_rosbag2_custom_data_and_colcos_bag_info_shows_them(tmp_path):
    from colcos_bag.report import format_info

    bag = tmp_path / "bag"
    writer = BagWriter(bag)
    writer.add_topic("/a", "sensor_msgs/msg/JointState", [Qos()])
    writer.add_topic("/b", "sensor_msgs/msg/JointState", [Qos()])
    writer.write("/a", 1, joint_state(1, 1.0))
    writer.custom_data.update(losses.custom_data({"/a": 3, "/b": None}))
    writer.close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    # rosbag2 reads custom_data as a mapping of strings.
    assert meta["custom_data"] == {"colcos_bag.missed_messages:/a": "3",
                                   "colcos_bag.missed_messages:/b": "unknown"}
    info = reader.bag_info(bag)
    assert info.missed == {"/a": 3, "/b": None}
    text = format_info(info)
    assert "Missed messages:   3 (publisher sequence gaps; 1 topics not countable)" in text
    assert "| Count:       1 | Missed: 3 |" in text and "| Missed: unknown |" in text
    (bag / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": {
        **meta, "custom_data": {"colcos_bag.missed_messages:/a": "-1"}}}))
    with pytest.raises(BagError, match="count -1 must be >= 0"):
        reader.bag_info(bag)


def test_recover_keeps_every_complete_chunk(tmp_path):
    bag = tmp_path / "bag"
    writer = BagWriter(bag, chunk_bytes=4096)
    writer.add_topic("/robot_1/wheel_cmd", "sensor_msgs/msg/JointState", [Qos()])
    data = [joint_state(k, float(k)) for k in range(300)]
    for k, cdr in enumerate(data):
        writer.write("/robot_1/wheel_cmd", k, cdr)
        if k == 149:
            writer.flush()
    size = (bag / "bag_0.mcap").stat().st_size
    with (bag / "bag_0.mcap").open("r+b") as stream:  # a record cut in the middle, too
        stream.truncate(size - 10)
    with pytest.raises(BagError, match="no metadata.yaml.*recover"):
        reader.bag_info(bag)
    result = recover(bag)
    kept = [r.data for r in reader.read_raw(bag)]
    assert kept == data[:len(kept)]
    chunk_messages = 4096 // len(data[0])
    assert 150 <= len(kept) < 300 and len(kept) >= 300 - 2 * chunk_messages
    assert result.messages == len(kept) == reader.bag_info(bag).message_count
    assert result.backup.name == "bag_0.mcap.unrecovered"
    with pytest.raises(BagError, match="closed properly"):
        recover(bag)


def test_cli_rejects_what_is_not_a_bag(tmp_path):
    done = subprocess.run([str(BIN / "colcos-bag"), "info", str(tmp_path)],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "is not a rosbag2 bag: no metadata.yaml" in done.stderr
    done = subprocess.run([str(BIN / "colcos-bag"), "play", str(tmp_path / "none")],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "is not a directory" in done.stderr
    done = subprocess.run([str(BIN / "colcos-bag"), "record", "-o", str(tmp_path / "b")],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "no topics to record" in done.stderr
    assert not (tmp_path / "b").exists()


# --- with ROS ----------------------------------------------------------------------------
@pytest.fixture
def udp_only(procs, monkeypatch):
    """Names UDP only; in the LOCALHOST range this changes nothing (docs/bag.md, item 4)."""
    monkeypatch.setenv("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    procs.env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    return procs


def wait_for(path: Path, text: str, timeout: float, count: int = 1) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.read_text(errors="replace").count(text) >= count:
            return
        time.sleep(0.05)
    raise AssertionError(f"{text!r} x{count} not in {path} after {timeout} s:\n"
                         + (path.read_text(errors="replace") if path.exists() else ""))


def publisher_script(count: int, period: float) -> str:
    return (
        "import sys, time, rclpy\n"
        "from std_msgs.msg import String\n"
        "from colcos_runtime import qos\n"
        "rclpy.init()\n"
        "node = rclpy.create_node('talker')\n"
        "pub = node.create_publisher(String, '/talk', qos.SENSOR_QOS)\n"
        "while pub.get_subscription_count() < 1: time.sleep(0.01)\n"
        "time.sleep(0.2)\n"
        f"for k in range({count}):\n"
        "    pub.publish(String(data=f'msg {k}'))\n"
        f"    time.sleep({period})\n"
        "print('published', flush=True)\n"
        "while rclpy.ok():  # until the test's SIGTERM (rclpy shuts down on it)\n"
        "    time.sleep(0.05)\n")


def talk_messages(bag: Path) -> list[str]:
    return [m.data for t, _, _, m in reader.read_messages(bag) if t == "/talk"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_closes_the_bag_with_every_message(udp_only, procs, tmp_path, sig):
    bag = tmp_path / "bag"
    rec = procs.start("rec", [str(BIN / "colcos-bag"), "record", "-o", str(bag), "/talk"])
    talker = procs.start("talker", [sys.executable, "-c", publisher_script(50, 0.002)])
    wait_for(talker.log_path, "published", 30.0)
    time.sleep(0.3)
    rec.send_signal(sig)
    assert rec.wait(timeout=10) == 0, rec.log_path.read_text()
    log = rec.log_path.read_text()
    assert f"recording stopped ({sig.name})" in log and "Messages:          50" in log
    assert talk_messages(bag) == [f"msg {k}" for k in range(50)]
    info = reader.bag_info(bag)
    topic = info.topic("/talk")
    assert (topic.type, topic.message_count) == ("std_msgs/msg/String", 50)
    assert topic.offered_qos[0].reliability == "reliable"


def test_sigkill_then_recover_loses_at_most_the_last_flush_period(udp_only, procs, tmp_path):
    bag = tmp_path / "bag"
    rec = procs.start("rec", [str(BIN / "colcos-bag"), "record", "-o", str(bag), "/talk",
                              "--flush-period", "0.5"])
    talker = procs.start("talker", [sys.executable, "-c", publisher_script(300, 0.005)])
    wait_for(talker.log_path, "published", 30.0)
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=10)
    done = procs.run([str(BIN / "colcos-bag"), "recover", str(bag)], 30)
    assert done.returncode == 0, done.stderr
    kept = talk_messages(bag)
    assert kept == [f"msg {k}" for k in range(len(kept))]  # a prefix, nothing out of order
    lost = 300 - len(kept)
    print(f"SIGKILL: kept {len(kept)} of 300 messages, lost {lost}")
    # Published at about 180/s (5 ms sleeps + overhead) and flushed every 0.5 s.
    assert 0 <= lost <= 150, done.stdout
    assert f"recovered {len(kept)} messages" in done.stdout


_BURST = """
import sys, time, rclpy
from pathlib import Path
from rclpy.qos import QoSProfile
from std_msgs.msg import String
from colcos_runtime import rosmain
rosmain.init(None)
node = rclpy.create_node("burst_talker")
pub = node.create_publisher(String, "/talk", QoSProfile(depth=1))  # reliable, keep last 1
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
time.sleep(0.5)
def slowly(k0):
    for k in range(k0, k0 + 5):
        pub.publish(String(data=f"msg {k}"))
        time.sleep(0.05)
slowly(0)
print("first", flush=True)
while not Path(sys.argv[1]).exists():  # the recorder is stopped now
    time.sleep(0.01)
for k in range(5, 305):  # 6 MB it cannot take: the one-deep queue keeps only the last
    pub.publish(String(data=f"msg {k} " + "x" * 20_000))
print("burst", flush=True)
while not Path(sys.argv[2]).exists():  # the recorder runs again
    time.sleep(0.01)
time.sleep(1.0)
slowly(305)
print("published", flush=True)
while rclpy.ok():  # until the test's SIGTERM (rclpy shuts down on it)
    time.sleep(0.05)
"""


def test_a_recording_counts_what_it_missed_from_the_publishers_sequence(procs, tmp_path):
    """A recorder that cannot keep up (here stopped with SIGSTOP during a burst into a
    keep-last-1 publisher) writes, per topic, how many messages it missed: received plus
    missed is what was published."""
    bag = tmp_path / "bag"
    rec = procs.start("rec", [str(BIN / "colcos-bag"), "record", "-o", str(bag), "/talk"])
    stopped, resumed = tmp_path / "stopped", tmp_path / "resumed"
    talker = procs.start("talker", [sys.executable, "-c", _BURST, str(stopped), str(resumed)])
    wait_for(talker.log_path, "first", 30.0)
    time.sleep(0.3)
    rec.send_signal(signal.SIGSTOP)
    try:
        stopped.touch()
        wait_for(talker.log_path, "burst", 30.0)
    finally:
        rec.send_signal(signal.SIGCONT)
    resumed.touch()
    wait_for(talker.log_path, "published", 30.0)
    time.sleep(0.5)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=10) == 0, rec.log_path.read_text()
    got = [int(text.split()[1]) for text in talk_messages(bag)]
    info = reader.bag_info(bag)
    print(f"burst of 300 into a stopped recorder: received {len(got)} of 310, "
          f"missed {info.missed}")
    assert got[:5] == list(range(5)) and got[-5:] == list(range(305, 310))
    assert got == sorted(got) and len(got) < 310
    assert info.missed == {"/talk": 310 - len(got)}
    assert f"Missed messages:   {310 - len(got)} (publisher sequence gaps)" in (
        rec.log_path.read_text())


def test_a_real_time_recording_says_what_it_missed(udp_only, procs, tmp_path):
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(SHORT_WORLD))
    out = tmp_path / "run"
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--out", str(out), "--no-plot",
                      "--record", "--config", str(world), "--timing", "realtime"], 120.0)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "the recorder neither" in (out / "logs" / "arena.log").read_text()
    info = reader.bag_info(out / "bag")
    assert set(info.missed) == {t.name for t in info.topics} and len(info.topics) >= 11
    assert all(isinstance(count, int) and count >= 0 for count in info.missed.values())
    shown = subprocess.run([str(BIN / "colcos-bag"), "info", str(out / "bag")],
                           capture_output=True, text=True, check=True).stdout
    assert f"Missed messages:   {sum(info.missed.values())} (publisher sequence gaps)" in shown
    assert shown.count("| Missed: ") == len(info.topics)
    print(f"real time, 2 robots: missed {sum(info.missed.values())} of "
          f"{info.message_count + sum(info.missed.values())} messages")


def deploy(procs: Processes, out: Path, *args: str, timeout: float = 120.0) -> dict:
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--out", str(out), "--no-plot",
                      "--record", *args], timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    record = json.loads((out / "result.json").read_text())
    unresponsive = [r["name"] for r in record["robots"] if not r["responsive"]]
    assert unresponsive == [], (
        f"{unresponsive} marked unresponsive: see docs/bag.md, 'Known problem' (the arena's "
        "start-up barrier counts the recorder as a robot)\n"
        + (out / "logs" / "arena.log").read_text())
    arena_log = (out / "logs" / "arena.log").read_text()
    if record["timing"] == "lockstep":  # the recorder was in the barrier all along
        assert "the recorder did not confirm" not in arena_log, arena_log
    return record


def expected_steps(record: dict) -> int:
    return round(record["sim_time_s"] / record["control_period_s"]) + 1


def assert_complete(bag: Path, record: dict) -> None:
    """Every reading, pose, command and clock tick of every step is in the bag."""
    info = reader.bag_info(bag)
    counts = {t.name: t.message_count for t in info.topics}
    steps = expected_steps(record)
    expected = {"/clock": steps}
    for robot in (r["name"] for r in record["robots"]):
        for kind in ("colour_sensors", "proximity", "tracked_pose", "wheel_cmd"):
            expected[f"/{robot}/{kind}"] = steps
    # A first reading the arena had to send again (resent_readings) is in the bag twice.
    resent = record.get("resent_readings", 0)
    readings = sum(counts.get(k, 0) for k in expected if k.endswith(("colour_sensors",
                                                                     "proximity")))
    assert readings == 2 * steps * len(record["robots"]) + 2 * resent
    dt_ns = round(record["control_period_s"] * 1e9)
    for robot in (r["name"] for r in record["robots"]):
        for kind in ("colour_sensors", "proximity"):
            topic = f"/{robot}/{kind}"
            stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                      for *_, m in reader.read_messages(bag, [topic])]
            assert sorted(set(stamps)) == [k * dt_ns for k in range(steps)], topic
            counts[topic] = len(set(stamps))
        # One answer per step; besides, a robot without readings for hold_after_s (a
        # step that took that long) sends one zero command stamped 1 ns after its last
        # reading: no answer to any reading, but a message it sent.
        topic = f"/{robot}/wheel_cmd"
        commands = [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, list(m.velocity))
                    for *_, m in reader.read_messages(bag, [topic])]
        answers = sorted(stamp for stamp, _ in commands if stamp % dt_ns == 0)
        assert answers == [k * dt_ns for k in range(steps)], topic
        assert all(stamp % dt_ns == 1 and velocity == [0.0, 0.0]
                   for stamp, velocity in commands if stamp % dt_ns), (topic, commands)
        counts[topic] = len(answers)
    wrong = {k: counts.get(k) for k in expected if counts.get(k) != expected[k]}
    assert wrong == {}, f"{steps} steps; {wrong}"
    # The publishers' sequence numbers show no gap on any topic.
    assert info.missed == dict.fromkeys(counts, 0)
    assert counts["/arena/pheromone_image"] >= 1 and counts["/arena/status"] >= 2
    types = {t.name: t.type for t in info.topics}
    assert types["/clock"] == "rosgraph_msgs/msg/Clock"
    assert types["/arena/status"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert info.topic("/arena/pheromone_image").offered_qos[0].durability == "transient_local"


def answers(commands: list[bytes], dt_ns: int) -> list[bytes]:
    """The wheel commands (CDR) stamped with a step: the answers to readings."""
    from rclpy.serialization import deserialize_message

    return [raw for raw in commands
            if codec.stamp_ns(deserialize_message(raw, JointState).header.stamp) % dt_ns == 0]


def test_recorded_deployment_is_complete_readable_and_replays_into_a_fresh_robot(
        udp_only, procs, tmp_path, ros_env):
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(SHORT_WORLD))
    out = tmp_path / "run"
    record = deploy(procs, out, "--config", str(world))
    bag = out / "bag"
    assert_complete(bag, record)
    assert_third_party_readers_agree(bag)
    dt_ns = round(record["control_period_s"] * 1e9)
    clocks = [m.clock.sec * 10**9 + m.clock.nanosec
              for t, _, _, m in reader.read_messages(bag, ["/clock"])]
    assert clocks == [k * dt_ns for k in range(expected_steps(record))]
    # The answers to the readings (not a zero command of a robot left without readings
    # for hold_after_s, which the bag may hold too).
    recorded = answers([r.data for r in reader.read_raw(bag, ["/robot_1/wheel_cmd"])], dt_ns)

    # Replay robot_1's sensors into a fresh robot_1 (same seed): the same commands.
    sink = CommandSink("robot_1", int(ros_env["ROS_DOMAIN_ID"]))
    try:
        robot = procs.start("robot", [str(BIN / "colcos-robot"), "--config", str(world),
                                      "--ros-args", "-r", "__ns:=/robot_1", "-p", "seed:=3"])
        player = procs.start("play", [str(BIN / "colcos-bag"), "play", str(bag), "--topics",
                                      "/robot_1/colour_sensors", "/robot_1/proximity",
                                      "--wait-for-subscribers", "30"])
        assert sink.spin_until(lambda: len(answers(sink.raw, dt_ns)) >= len(recorded),
                               60.0), (
            f"{len(answers(sink.raw, dt_ns))} of {len(recorded)} commands\nplayer:\n"
            f"{player.log_path.read_text()}\nrobot:\n{robot.log_path.read_text()}")
        assert player.wait(timeout=30) == 0
        assert sink.spin_until(lambda: False, 0.3) is False  # nothing more arrives
        assert answers(sink.raw, dt_ns) == recorded
    finally:
        sink.close()


@pytest.mark.parametrize("log_format", ["[{severity}] [{name}]: {message}", "{message}"])
def test_a_recorded_start_waits_on_the_recorders_matched_file_not_its_log(
        udp_only, procs, tmp_path, log_format):
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(SHORT_WORLD))
    out = tmp_path / "run"
    robots = SHORT_WORLD["robots"]["count"]
    # A run directory used before: an earlier recorder's matched file must not pass for ours.
    (out / "logs").mkdir(parents=True)
    (out / "logs" / "recorder-matched.txt").write_text("".join(
        f"/robot_{i}/wheel_cmd\n" for i in range(1, robots + 1)) + "/stale\n")
    procs.env["RCUTILS_CONSOLE_OUTPUT_FORMAT"] = log_format
    done = procs.run([str(ROOT / "scripts" / "deploy.sh"), "--out", str(out), "--no-plot",
                      "--record", "--config", str(world)], 120.0)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "going on" not in done.stderr and "trial starts" in done.stdout, done.stderr
    matched = (out / "logs" / "recorder-matched.txt").read_text().splitlines()
    assert "/stale" not in matched
    assert matched == sorted(matched) and len(set(matched)) == len(matched)
    assert {f"/robot_{i}/wheel_cmd" for i in range(1, robots + 1)} <= set(matched)
    assert_complete(out / "bag", json.loads((out / "result.json").read_text()))


@pytest.mark.parametrize("load", ["idle", "both cores busy"])
def test_twelve_robots_at_full_speed_every_message_is_recorded(udp_only, procs, tmp_path,
                                                               load):
    """In lockstep the recorder is in the step barrier: the bag holds every message of
    every step, also while a busy loop runs on every core."""
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump({"robots": {"count": 12}, "trial": {"t_out_s": 4.0}}))
    out = tmp_path / "run"
    with cpu_hogs(0 if load == "idle" else None):
        record = deploy(procs, out, "--config", str(world), timeout=300.0)
    assert len(record["robots"]) == 12
    assert_complete(out / "bag", record)
    print(f"N = 12 ({load}): {expected_steps(record)} steps, "
          f"{reader.bag_info(out / 'bag').message_count} messages, real-time factor "
          f"{record['real_time_factor']}")


def test_a_recorded_evolving_world_holds_every_image_the_screen_showed(udp_only, procs, tmp_path):
    # Bags replay the same field: the arena re-renders an evolving world's screen
    # once an image period and at releases; every image is recorded, stamped with its step,
    # and equal to the screen the batch engine's simulation shows at that step.
    from colcos_interfaces_py import world as world_config
    from colcos_experiments import engine
    from colcos_arena import pheromones
    from colcos_interfaces_py import codec

    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump({  # robot_1 8 cm from its goal, robot_2 about 30 cm
        "robots": {"count": 2, "poses": [[0.525, 0.40, 0.0], [1.15, 0.40, 3.14159]]},
        "goals": {"grid": [2, 1]},
        "trial": {"t_out_s": 20.0, "seed": 3, "image_period_s": 1.3},  # 6.5 steps
        "repellent": {"half_life_s": 3.0, "diffusion_m2_s": 2.0e-5}}))
    out = tmp_path / "run"
    record = deploy(procs, out, "--config", str(world))
    cfg = world_config.load(world)
    dt_ns = cfg.dt_ns
    images = {codec.stamp_ns(m.header.stamp) // dt_ns: codec.decode_rgb_image(m)
              for *_, m in reader.read_messages(out / "bag", ["/arena/pheromone_image"])}
    last = expected_steps(record) - 1
    periods = {k for k in range(1, last + 1) if pheromones.image_epoch(cfg, k * cfg.dt)
               != pheromones.image_epoch(cfg, (k - 1) * cfg.dt)}
    assert {0} | periods <= set(images), sorted(images)  # the start and every period
    final = engine.run(cfg, [3]).sim
    releases = {int(k) + 1 for k in final.release_step[0] if k < last}  # shown from the next
    assert releases and releases - periods and releases <= set(images), sorted(images)
    assert final.released[0].all() and record["success"] is bool(final.success[0]) is True
    steps = final.release_step.copy()
    for k, image in sorted(images.items()):
        sim = engine.subset(final, np.array([0]))
        sim.step = k  # the screen at the start of step k: releases made before it
        sim.released = final.released & (steps < k)
        sim.release_step = np.where(sim.released, steps, -1)
        sim.order_deposits()
        assert (image == sim.image(0)).all(), f"image stamped at step {k}"
