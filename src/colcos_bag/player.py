"""The player node: republishes a bag's serialized messages with their recorded timing.

Message k is published at ``start + (t_k - t_0) / rate`` on the steady clock, with each
topic's recorded QoS (:func:`colcos_bag.qos.playback_profile`). With ``clock_hz`` it also
publishes ``/clock`` with the playback time (the bag's log time) at that rate, and the bag's
own /clock messages are left out. Between messages the node is spun, so it stays responsive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from colcos_bag import reader, rosqos
from colcos_bag.errors import BagError
from colcos_bag.qos import Qos, playback_profile
from colcos_bag.recorder import message_class

PLAYER_NODE = "colcos_bag_player"
CLOCK_TOPIC = "/clock"


@dataclass(frozen=True)
class PlayOptions:
    """How to play: speed factor, topic filter, /clock rate (None: none), loop, wait."""

    rate: float = 1.0
    topics: tuple[str, ...] = ()
    clock_hz: float | None = None
    loop: bool = False
    wait_for_subscribers_s: float = 0.0


class PlayerNode(Node):
    """Plays one bag; :meth:`play` returns when it is done (never, with ``loop``)."""

    def __init__(self, bag: Path, options: PlayOptions) -> None:
        super().__init__(PLAYER_NODE)
        self.bag = bag
        self.options = options
        self.info = reader.bag_info(bag)
        known = {t.name for t in self.info.topics}
        unknown = [t for t in options.topics if t not in known]
        if unknown:
            raise BagError(f"topics {', '.join(unknown)} are not in bag {str(bag)!r}; it has "
                           f"{', '.join(sorted(known))}")
        chosen = [t for t in self.info.topics
                  if (not options.topics or t.name in options.topics)
                  and not (options.clock_hz is not None and t.name == CLOCK_TOPIC)]
        self.publishers_by_topic = {
            t.name: self.create_publisher(message_class(t.type), t.name,
                                          rosqos.to_rclpy(playback_profile(t.offered_qos)))
            for t in chosen}
        self.clock_pub = (self.create_publisher(Clock, CLOCK_TOPIC, rosqos.to_rclpy(Qos(depth=1)))
                          if options.clock_hz is not None else None)
        self.published = 0
        for topic in chosen:
            self.get_logger().info(f"playing {topic.name} [{topic.type}] "
                                   f"({topic.message_count} messages)")

    def _spin_for(self, seconds: float) -> None:
        import rclpy

        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            rclpy.spin_once(self, timeout_sec=min(left, 0.05))

    def wait_for_subscribers(self) -> None:
        """Wait until every played topic has a subscriber (or the time is up: a warning)."""
        deadline = time.monotonic() + self.options.wait_for_subscribers_s
        while time.monotonic() < deadline:
            lonely = [t for t, p in self.publishers_by_topic.items()
                      if p.get_subscription_count() < 1]
            if not lonely:
                return
            self._spin_for(0.02)
        lonely = [t for t, p in self.publishers_by_topic.items() if p.get_subscription_count() < 1]
        if lonely:
            self.get_logger().warning(f"playing without subscribers on {', '.join(lonely)}")

    def play(self) -> None:
        """Publish the messages with their timing (scaled by ``rate``)."""
        if self.options.wait_for_subscribers_s > 0:
            self.wait_for_subscribers()
        while True:
            self._play_once()
            if not self.options.loop:
                return

    def _play_once(self) -> None:
        rate = self.options.rate
        period = 1.0 / self.options.clock_hz if self.options.clock_hz else None
        start = time.monotonic()
        first: int | None = None
        next_clock = start
        for message in reader.read_raw(self.bag, list(self.publishers_by_topic)):
            if first is None:
                first = message.log_time_ns
            due = start + (message.log_time_ns - first) / 1e9 / rate
            while True:
                now = time.monotonic()
                if period is not None and now >= next_clock:
                    self._publish_clock(first, start, now, rate)
                    next_clock += period
                if now >= due:
                    break
                wake = due if period is None else min(due, next_clock)
                self._spin_for(min(wake - now, 0.05))
            self.publishers_by_topic[message.topic].publish(message.data)
            self.published += 1

    def _publish_clock(self, first: int, start: float, now: float, rate: float) -> None:
        assert self.clock_pub is not None
        stamp = first + int((now - start) * rate * 1e9)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(stamp, 1_000_000_000)
        self.clock_pub.publish(msg)
