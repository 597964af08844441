"""colcos-bag play --loop / --clock and record --use-sim-time, with ROS (own domain, loopback).

The played bags are written in-process: ten wheel commands 100 ms apart (log times from
T0 = 1000 s) and the bag's own /clock, whose values (5 s + k ns) differ from its log times,
so that the bag's clock and the player's clock cannot be mistaken for each other.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest
from support import BIN, Processes
from rclpy.qos import QoSProfile
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from rosprobe import _Participant
from sensor_msgs.msg import JointState
from test_bag_record import joint_state, wait_for

from colcos_bag import reader
from colcos_interfaces_py.qos import Qos
from colcos_bag.writer import BagWriter

JAZZY = get_typestore(Stores.ROS2_JAZZY)
T0 = 1000 * 10**9
STEP = 100_000_000
COUNT = 10
BAG_CLOCK = [5 * 10**9 + k for k in range(COUNT)]
CMD = "/robot_1/wheel_cmd"


def clock_cdr(stamp_ns: int) -> bytes:
    types = JAZZY.types
    msg = types["rosgraph_msgs/msg/Clock"](clock=types["builtin_interfaces/msg/Time"](
        sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9))
    return bytes(JAZZY.serialize_cdr(msg, "rosgraph_msgs/msg/Clock"))


def write_bag(path: Path, count: int = COUNT) -> Path:
    writer = BagWriter(path)
    writer.add_topic(CMD, "sensor_msgs/msg/JointState", [Qos()])
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [Qos()])
    for k in range(count):
        writer.write("/clock", T0 + k * STEP, clock_cdr(BAG_CLOCK[k]))
        writer.write(CMD, T0 + k * STEP + 1, joint_state(k, float(k)))
    writer.close()
    return path


class Listener(_Participant):
    """Takes /clock and the played wheel commands, in arrival order."""

    def __init__(self, domain: int, clock: bool = True, cmd: bool = True) -> None:
        super().__init__("replay_listener", domain)
        self.got: list[tuple[str, int]] = []  # ("clock", ns) or ("cmd", k)
        deep = QoSProfile(depth=1000)
        self.subs = []
        if clock:
            self.subs.append(self.node.create_subscription(
                Clock, "/clock", lambda m: self.got.append(
                    ("clock", m.clock.sec * 10**9 + m.clock.nanosec)), deep))
        if cmd:
            self.subs.append(self.node.create_subscription(
                JointState, CMD, lambda m: self.got.append(("cmd", round(m.velocity[0]))),
                deep))

    def of(self, kind: str) -> list[int]:
        return [v for k, v in self.got if k == kind]


@pytest.fixture
def listener(ros_env: dict[str, str]):
    node = Listener(int(ros_env["ROS_DOMAIN_ID"]))
    try:
        yield node
    finally:
        node.close()


def play(procs: Processes, bag: Path, *args: str, name: str = "play"):
    return procs.start(name, [str(BIN / "colcos-bag"), "play", str(bag),
                              "--wait-for-subscribers", "30", *args])


def ticks(hz: float, rate: float = 1.0) -> list[int]:
    """The player's /clock of one pass: from the first played message's log time, every
    rate/hz s of bag time, up to the last message."""
    first, last = T0 + 1, T0 + (COUNT - 1) * STEP + 1
    tick = round(1e9 * rate / hz)
    return [first + j * tick for j in range((last - first) // tick + 1)]


def test_play_without_clock_replays_the_bags_own_clock(procs, listener, tmp_path):
    player = play(procs, write_bag(tmp_path / "bag"))
    assert listener.spin_until(lambda: len(listener.got) >= 2 * COUNT, 30.0), (
        player.log_path.read_text())
    assert player.wait(timeout=10) == 0
    listener.spin_until(lambda: False, 0.3)
    assert listener.of("clock") == BAG_CLOCK
    assert listener.of("cmd") == list(range(COUNT))
    assert f"published {2 * COUNT} messages" in player.log_path.read_text()
    assert "acknowledged" not in player.log_path.read_text()  # drained at once


_STALLED = """
import sys, rclpy
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from colcos_runtime import rosmain
rosmain.init(None)
node = rclpy.create_node("stalled_listener")
node.create_subscription(JointState, sys.argv[1], lambda m: None, QoSProfile(depth=1000))
print("ready", flush=True)
rclpy.spin(node)
"""


def test_play_waits_for_every_subscriber_to_acknowledge_before_it_exits(procs, tmp_path):
    # A subscriber matched late would lose the last samples of a short bag if the player
    # exited before they were re-sent: the player waits, up to DRAIN_S, for every reliable
    # sample to be acknowledged. A stopped subscriber never does.
    import os

    from colcos_bag.player import DRAIN_S

    sub = procs.start("stalled", [sys.executable, "-c", _STALLED, CMD])
    wait_for(sub.log_path, "ready", 30.0)
    player = play(procs, write_bag(tmp_path / "bag"), "--topics", CMD)
    try:
        wait_for(player.log_path, "every topic has a subscriber", 30.0)
        os.kill(sub.pid, signal.SIGSTOP)  # matched by the player, and now it never answers
        started = time.monotonic()
        assert player.wait(timeout=30) == 0
        took = time.monotonic() - started
    finally:
        os.kill(sub.pid, signal.SIGCONT)
    log = player.log_path.read_text()
    assert f"not every subscriber acknowledged {CMD} within {DRAIN_S} s" in log, log
    assert took >= (COUNT - 1) * STEP / 1e9 + DRAIN_S  # the settling second, the bag, 5 s
    assert f"published {COUNT} messages" in log


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_play_clock_publishes_the_bag_time_not_the_bags_clock(procs, listener, tmp_path,
                                                              rate):
    started = time.monotonic()
    player = play(procs, write_bag(tmp_path / "bag"), "--clock", "20", "--rate", repr(rate))
    expected = ticks(20.0, rate)
    assert len(expected) == (19 if rate == 1.0 else 10)
    assert listener.spin_until(lambda: len(listener.got) >= COUNT + len(expected), 30.0), (
        player.log_path.read_text())
    assert player.wait(timeout=10) == 0
    listener.spin_until(lambda: False, 0.3)
    assert listener.of("clock") == expected  # every tick, and none of the bag's own /clock
    assert listener.of("cmd") == list(range(COUNT))
    # Each message comes after the tick of its own time (published first when both are due).
    for k in range(COUNT):
        before = listener.got[:listener.got.index(("cmd", k))]
        latest = max(v for kind, v in before if kind == "clock")
        assert T0 + k * STEP + 1 - round(1e9 * rate / 20) < latest <= T0 + k * STEP + 1
    assert f"published {COUNT} messages" in player.log_path.read_text()
    assert time.monotonic() - started >= (COUNT - 1) * STEP / 1e9 / rate


def test_play_loop_repeats_the_bag_until_sigint(procs, listener, tmp_path):
    player = play(procs, write_bag(tmp_path / "bag"), "--loop", "--clock", "20")
    passes = 3
    assert listener.spin_until(lambda: len(listener.of("cmd")) >= passes * COUNT + 1, 30.0), (
        player.log_path.read_text())
    player.send_signal(signal.SIGINT)
    assert player.wait(timeout=10) == 130
    listener.spin_until(lambda: False, 0.3)
    cmds, clocks = listener.of("cmd"), listener.of("clock")
    # Pass after pass the same messages, and the clock starts again at the bag's start.
    assert cmds == (list(range(COUNT)) * (len(cmds) // COUNT + 1))[:len(cmds)]
    assert clocks == (ticks(20.0) * (len(clocks) // 19 + 1))[:len(clocks)]
    assert len(cmds) > passes * COUNT and len(clocks) > passes * 19
    assert "colcos-bag: playback interrupted" in player.log_path.read_text()


def test_play_loop_of_a_bag_with_nothing_to_play_ends(procs, tmp_path):
    """--loop over no message neither spins a core nor ignores SIGINT and SIGTERM."""
    bag = tmp_path / "empty"
    writer = BagWriter(bag)
    writer.add_topic(CMD, "sensor_msgs/msg/JointState", [Qos()])
    writer.close()
    done = procs.run([str(BIN / "colcos-bag"), "play", str(bag), "--loop"], 30)
    assert done.returncode == 0, done.stderr
    assert "no message to play: not looping" in done.stderr
    assert "published 0 messages" in done.stdout


def test_play_waits_for_a_clock_subscriber(procs, ros_env, tmp_path):
    """--wait-for-subscribers waits for a /clock subscriber too, and the first ticks reach
    a subscriber that the player matched before it matched the player (discovery is not
    symmetric; the clock's depth-1 history alone would lose them)."""
    bag = write_bag(tmp_path / "bag")
    player = play(procs, bag, "--clock", "20", "--topics", CMD)
    # A subscriber of the messages only: the player waits on for a /clock subscriber.
    domain = int(ros_env["ROS_DOMAIN_ID"])
    cmds = Listener(domain, clock=False)
    try:
        assert not cmds.spin_until(lambda: cmds.got, 2.0)
        assert player.poll() is None
        clocks = Listener(domain, cmd=False)
        try:
            assert clocks.spin_until(lambda: len(clocks.got) >= 19, 30.0), (
                clocks.got, player.log_path.read_text())
            assert player.wait(timeout=10) == 0
            assert clocks.of("clock") == ticks(20.0)
        finally:
            clocks.close()
        assert cmds.spin_until(lambda: len(cmds.got) >= COUNT, 5.0)
        assert cmds.of("cmd") == list(range(COUNT))
    finally:
        cmds.close()


# --- record --use-sim-time ---------------------------------------------------------------
def sim_publisher(ticks_count: int, gap: float, clock_readers: int) -> str:
    """A node publishing /clock (100 s + k * 0.1 s), then ``gap`` s later /talk 'msg k'."""
    return (
        "import time, rclpy\n"
        "from rosgraph_msgs.msg import Clock\n"
        "from std_msgs.msg import String\n"
        "from colcos_interfaces_py import codec\nfrom colcos_runtime import qos\n"
        "rclpy.init()\n"
        "node = rclpy.create_node('sim_talker')\n"
        "clock = node.create_publisher(Clock, '/clock', qos.CLOCK_QOS)\n"
        "talk = node.create_publisher(String, '/talk', qos.SENSOR_QOS)\n"
        "while (talk.get_subscription_count() < 1\n"
        f"       or clock.get_subscription_count() < {clock_readers}):\n"
        "    time.sleep(0.01)\n"
        "time.sleep(0.3)\n"
        f"for k in range({ticks_count}):\n"
        "    clock.publish(Clock(clock=codec.time_msg(100 * 10**9 + k * 10**8)))\n"
        f"    time.sleep({gap})\n"
        "    talk.publish(String(data=f'msg {k}'))\n"
        f"    time.sleep({gap})\n"
        "print('published', flush=True)\n"
        "while rclpy.ok():  # until the test's SIGTERM (rclpy shuts down on it)\n"
        "    time.sleep(0.05)\n")


def record(procs: Processes, bag: Path, *args: str, ticks_count: int = 30,
           gap: float = 0.05):
    rec = procs.start("rec", [str(BIN / "colcos-bag"), "record", "-o", str(bag), "/talk",
                              "/clock", *args])
    # The recorder's /clock readers: its recording subscription (and rclpy's time source).
    readers = 2 if "--use-sim-time" in args else 1
    talker = procs.start("talker", [sys.executable, "-c",
                                    sim_publisher(ticks_count, gap, readers)])
    wait_for(talker.log_path, "published", 30.0)
    time.sleep(0.3)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=10) == 0, rec.log_path.read_text()
    return [(t, stamp, getattr(m, "data", None) or m.clock.sec * 10**9 + m.clock.nanosec)
            for t, _, stamp, m in reader.read_messages(bag)]


def test_recorder_logs_a_clock_tick_the_time_source_has_not_taken_yet(ros_env, tmp_path):
    """A recorded /clock message is logged at its own time, not the node's ROS time: rclpy's
    time source (a reader of its own) may not have taken that tick yet, and the tick and
    the messages right after it would be logged with the tick before. Here the time
    source never gets a tick (no /clock publisher)."""
    import rclpy

    from colcos_bag.recorder import RecorderNode
    from colcos_bag.selection import TopicSelection

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    writer = BagWriter(tmp_path / "bag")
    node = RecorderNode(writer, TopicSelection(("/clock", "/talk")), use_sim_time=True,
                        context=context)
    try:
        assert node.clock.now().nanoseconds == 0  # no tick taken by the time source
        node.types.update({"/clock": "rosgraph_msgs/msg/Clock",
                           "/talk": "std_msgs/msg/String"})
        talk = bytes(JAZZY.serialize_cdr(JAZZY.types["std_msgs/msg/String"](data="hi"),
                                         "std_msgs/msg/String"))
        for tick in (7 * 10**9, 7 * 10**9 + 5, 3 * 10**9):  # also back (a looped bag)
            node._callback("/clock")(clock_cdr(tick), {})
            node._callback("/talk")(talk, {})
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert [(r.topic, r.log_time_ns) for r in reader.read_raw(tmp_path / "bag")] == [
        ("/clock", 3 * 10**9), ("/talk", 3 * 10**9), ("/clock", 7 * 10**9),
        ("/talk", 7 * 10**9), ("/clock", 7 * 10**9 + 5), ("/talk", 7 * 10**9 + 5)]


def test_record_use_sim_time_log_times_follow_clock(procs, tmp_path):
    got = record(procs, tmp_path / "bag", "--use-sim-time")
    ticks_ns = [100 * 10**9 + k * 10**8 for k in range(30)]
    assert [(stamp, value) for t, stamp, value in got if t == "/clock"] == [
        (v, v) for v in ticks_ns]
    # Each message is logged with the latest /clock published before it.
    assert [(stamp, value) for t, stamp, value in got if t == "/talk"] == [
        (v, f"msg {k}") for k, v in enumerate(ticks_ns)]
    info = reader.bag_info(tmp_path / "bag")
    assert (info.start_ns, info.duration_ns) == (ticks_ns[0], ticks_ns[-1] - ticks_ns[0])


def test_record_without_sim_time_logs_the_system_clock(procs, tmp_path):
    before = time.time_ns()
    got = record(procs, tmp_path / "bag", ticks_count=5, gap=0.02)
    after = time.time_ns()
    assert [v for t, _, v in got if t == "/talk"] == [f"msg {k}" for k in range(5)]
    stamps = [s for _, s, _ in got]
    assert len(stamps) == 10 and stamps == sorted(stamps)
    assert before < stamps[0] and stamps[-1] < after
