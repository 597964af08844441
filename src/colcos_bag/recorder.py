"""The recorder node: discovers topics, subscribes with ``raw=True``, writes a bag.

Every ``discovery_period_s`` it looks at the graph and subscribes to the new topics the
selection wants (topics that appear later are recorded from then on). The subscription's
reliability and durability follow the publishers' offers as rosbag2 does (reliable and
transient local only when every publisher offers it; reliable/volatile while a topic has no
publisher yet), with a deep keep-last queue so that a busy recorder never slows a
publisher. A topic's offered QoS is what its publishers offer when its first message
arrives (or when the bag is closed, for topics that stayed silent).

With ``use_sim_time`` a message's log time is the node's ROS time (rclpy's time source, a
best-effort depth-1 /clock reader), but never earlier than the latest /clock message the
recording subscription has taken, and a recorded /clock message is logged at its own time:
two readers of one /clock sample take it at different moments, so a message published
right after a tick would otherwise at times be logged with the tick before.

The recorder takes part in the arena's lockstep barrier when the arena asks it to
(``colcos-arena --wait-for-recorder``): each request on ``names.STEP_SENT`` lists, per topic,
how many messages the arena sent or took; once the bag holds at least that many of every
listed topic the recorder records (others are not its business), it answers on
``names.STEP_RECORDED``. A newer request stands for the older ones (the counts only grow).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from rclpy.clock import Clock
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock_type import ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import UInt64

from colcos_bag.losses import SequenceTally, custom_data
from colcos_bag.messages import message_class
from colcos_bag.selection import TopicSelection
from colcos_bag.writer import BagWriter
from colcos_interfaces_py import names
from colcos_runtime import qos as rosqos
from colcos_runtime import step_barrier

RECORDER_NODE = names.BAG_RECORDER_NODE
QUEUE_DEPTH = 1000


class RecorderNode(Node):
    """Records the selected topics of the graph into ``writer``."""

    def __init__(self, writer: BagWriter, selection: TopicSelection, *,
                 use_sim_time: bool = False, discovery_period_s: float = 0.05,
                 flush_period_s: float = 1.0, report_period_s: float = 5.0,
                 matched_file: Path | None = None, context: Context | None = None) -> None:
        super().__init__(RECORDER_NODE, context=context, parameter_overrides=[
            Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time)])
        self.writer = writer
        self.selection = selection
        self.subs: dict[str, Subscription] = {}
        self.matched: set[str] = set()  # subscriptions matched with every publisher
        self.matched_file = matched_file
        self.types: dict[str, str] = {}
        self.tallies: dict[str, SequenceTally] = {}  # what each topic missed (losses.py)
        self.skipped: set[str] = set()
        self.clock = self.get_clock()
        self.use_sim_time = use_sim_time
        self.last_clock_ns = 0  # the latest recorded /clock message's time (sim time)
        # The arena's pending step request: its total, and the recorded topics still short
        # of their count (topic: count).
        self.step_total: int | None = None
        self.step_short: dict[str, int] = {}
        self.step_pub = self.create_publisher(UInt64, names.STEP_RECORDED,
                                              rosqos.STEP_BARRIER_QOS)
        self.step_sub = self.create_subscription(DiagnosticArray, names.STEP_SENT,
                                                 self._on_step_sent, rosqos.STEP_BARRIER_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.discovery_timer = self.create_timer(discovery_period_s, self.discover, clock=steady)
        self.flush_timer = self.create_timer(flush_period_s, self.writer.flush, clock=steady)
        self.report_timer = self.create_timer(report_period_s, self.report, clock=steady)
        time_source = "/clock (sim time)" if use_sim_time else "the system clock"
        self.get_logger().info(f"recording into {writer.path}; timestamps from {time_source}")
        self._write_matched()
        self.discover()

    def discover(self) -> None:
        """Subscribe to the wanted topics that are not recorded yet; report matches."""
        for name, sub in self.subs.items():
            if name not in self.matched and sub.get_publisher_count() >= max(1, len(
                    self.get_publishers_info_by_topic(name))):
                self.matched.add(name)
                self.get_logger().info(f"matched {name}")
                self._write_matched()
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or name in self.skipped or not self.selection.wants(name):
                continue
            if len(types) != 1:
                self.skipped.add(name)
                self.get_logger().warning(f"not recording {name}: it has several types "
                                          f"{', '.join(types)}")
                continue
            try:
                cls = message_class(types[0])
            except (ImportError, AttributeError, ValueError):
                self.skipped.add(name)
                self.get_logger().warning(f"not recording {name}: type {types[0]} is not "
                                          "installed")
                continue
            self.types[name] = types[0]
            # rclpy passes a two-argument callback the MessageInfo too (its annotation
            # names only the one-argument form).
            self.subs[name] = self.create_subscription(
                cls, name, self._callback(name),  # type: ignore[arg-type]
                self._request_qos(name), raw=True)
            self.get_logger().info(f"recording {name} [{types[0]}]")

    def _on_step_sent(self, msg: DiagnosticArray) -> None:
        """The arena asks whether the bag has every message it counts (module docstring)."""
        try:
            counts = step_barrier.request_counts(msg)
        except ValueError as err:
            self.get_logger().warning(f"ignoring a step request: {err}",
                                      throttle_duration_sec=5.0)
            return
        self.step_total = sum(counts.values())
        self.step_short.clear()  # the same dict: each topic's callback holds it
        self.step_short.update((topic, count) for topic, count in counts.items()
                               if self._records(topic) and self._taken(topic) < count)
        if not self.step_short:
            self._confirm_step()

    def _records(self, topic: str) -> bool:
        """The topic is one we record, or will once it is discovered."""
        return topic in self.subs or (self.selection.wants(topic)
                                      and topic not in self.skipped)

    def _taken(self, topic: str) -> int:
        record = self.writer.topics.get(topic)
        return 0 if record is None else record.message_count

    def _confirm_step(self) -> None:
        if self.step_total is not None:
            self.step_pub.publish(step_barrier.confirmation(self.step_total))
            self.step_total = None

    def _write_matched(self) -> None:
        """Rewrite ``matched_file`` (atomically): every topic whose publishers all match one
        of our subscriptions, one a line, sorted. A launcher waits on it (not on the log)."""
        if self.matched_file is None:
            return
        tmp = self.matched_file.with_name(self.matched_file.name + ".tmp")
        tmp.write_text("".join(f"{name}\n" for name in sorted(self.matched)), encoding="utf-8")
        tmp.replace(self.matched_file)

    def _request_qos(self, topic: str) -> QoSProfile:
        return rosqos.following([info.qos_profile
                                 for info in self.get_publishers_info_by_topic(topic)],
                                QUEUE_DEPTH)

    def log_time_ns(self) -> int:
        """The log time of a message received now (see the module docstring)."""
        now = self.clock.now().nanoseconds
        return max(now, self.last_clock_ns) if self.use_sim_time else now

    def _callback(self, topic: str) -> Callable[[bytes, Mapping[str, object]], None]:
        """The subscription callback of ``topic``: it takes rclpy's MessageInfo too."""
        write = self.writer.write
        sim_clock = (self.use_sim_time and topic == names.CLOCK
                     and self.types[topic] == "rosgraph_msgs/msg/Clock")
        short = self.step_short
        tally = self.tallies.setdefault(topic, SequenceTally())

        def on_message(data: bytes, info: Mapping[str, object]) -> None:
            if topic not in self.writer.topics:
                self._add_topic(topic)
            sequence = info.get("publication_sequence_number")
            tally.take(sequence if isinstance(sequence, int) else None)
            if sim_clock:
                tick = deserialize_message(data, ClockMsg).clock
                self.last_clock_ns = tick.sec * 1_000_000_000 + tick.nanosec
                write(topic, self.last_clock_ns, data)
            else:
                write(topic, self.log_time_ns(), data)
            if short and topic in short and self._taken(topic) >= short[topic]:
                del short[topic]
                if not short:
                    self._confirm_step()
        return on_message

    def _add_topic(self, topic: str) -> None:
        infos = self.get_publishers_info_by_topic(topic)
        hashes = {str(i.topic_type_hash) for i in infos if str(i.topic_type_hash).startswith(
            "RIHS01_")}
        self.writer.add_topic(topic, self.types[topic],
                              [rosqos.from_rclpy(i.qos_profile) for i in infos],
                              hashes.pop() if len(hashes) == 1 else None)
        if len(infos) > 1 and topic in self.tallies:  # their numbers interleave
            self.tallies[topic].countable = False

    def finish(self) -> None:
        """Declare the subscribed topics that stayed silent (they appear with 0 messages),
        and write what each topic missed into the bag's metadata (``colcos_bag.losses``)."""
        for topic in self.subs:
            if topic not in self.writer.topics:
                self._add_topic(topic)
        self.writer.custom_data.update(custom_data(
            {topic: tally.count for topic, tally in self.tallies.items()}))

    def report(self) -> None:
        summary = self.writer.summary
        self.get_logger().info(f"{summary.message_count} messages on "
                               f"{len(summary.topics)}/{len(self.subs)} topics so far")
