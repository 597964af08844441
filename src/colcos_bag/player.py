"""The player node: republishes a bag's serialized messages with their recorded timing.

Message k is published at ``start + (t_k - t_0) / rate`` on the steady clock, with each
topic's recorded QoS (:func:`colcos_bag.metadata_qos.playback_profile`); ``t_0`` is the first played
message's log time. With ``clock_hz`` it also publishes ``/clock`` with the playback time
(the bag's log time): tick j carries ``t_0 + j * rate / clock_hz`` and goes out when the
playback reaches it, before any message due at the same moment, up to the last message; the
bag's own /clock messages are left out. Each pass of ``loop`` starts again at ``t_0``.
Between messages the node is spun, so it stays responsive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock

from colcos_bag import reader
from colcos_bag.errors import BagError
from colcos_bag.messages import message_class
from colcos_bag.metadata_qos import playback_profile
from colcos_interfaces_py.qos import Qos
from colcos_runtime import qos as rosqos

PLAYER_NODE = "colcos_bag_player"
CLOCK_TOPIC = "/clock"
# After every played topic has a subscriber: time for the subscribers' side of discovery.
# The player can see a subscriber before that subscriber has matched the player's writer;
# a reliable keep-all queue re-sends it what was sent in between once it has, and this
# second lets the playback start with every subscriber matched.
SETTLE_S = 1.0
# At the end, how long to wait for every subscriber to acknowledge every reliable sample: a
# subscriber the player matched but which had not matched the player yet gets the samples
# re-sent once it has, but only while the player's publishers exist (a listener would
# miss the last messages of a short bag as the player exits).
DRAIN_S = 5.0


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
        # Keep-all as the played reliable topics: a subscriber that the publisher has
        # matched but that has not matched it yet gets the first ticks once it has.
        self.clock_pub = (self.create_publisher(Clock, CLOCK_TOPIC, rosqos.to_rclpy(
            Qos(history="keep_all"))) if options.clock_hz is not None else None)
        self.published = 0
        self.to_play = sum(t.message_count for t in chosen)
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

    def _all_publishers(self) -> dict[str, Publisher]:
        """Every topic the player publishes, with /clock when it publishes the clock."""
        pubs = dict(self.publishers_by_topic)
        if self.clock_pub is not None:
            pubs[CLOCK_TOPIC] = self.clock_pub
        return pubs

    def _lonely(self) -> list[str]:
        return [t for t, p in self._all_publishers().items() if p.get_subscription_count() < 1]

    def wait_for_subscribers(self) -> None:
        """Wait until every played topic (and /clock, with ``clock_hz``) has a subscriber,
        then ``SETTLE_S`` more (or the time is up: a warning)."""
        deadline = time.monotonic() + self.options.wait_for_subscribers_s
        while time.monotonic() < deadline:
            if not self._lonely():
                self.get_logger().info(f"every topic has a subscriber; playing in {SETTLE_S} s")
                self._spin_for(SETTLE_S)
                return
            self._spin_for(0.02)
        lonely = self._lonely()
        if lonely:
            self.get_logger().warning(f"playing without subscribers on {', '.join(lonely)}")

    def play(self) -> None:
        """Publish the messages with their timing (scaled by ``rate``).

        With ``loop`` and no message to play, it plays once (nothing) and says so: a loop
        over nothing would spin without ever waiting, deaf to SIGINT and SIGTERM.
        """
        if self.options.wait_for_subscribers_s > 0:
            self.wait_for_subscribers()
        if self.options.loop and self.to_play == 0:
            self.get_logger().warning("no message to play: not looping")
        while True:
            self._play_once()
            if not self.options.loop or self.to_play == 0:
                break
        self.drain()

    def drain(self, seconds: float = DRAIN_S) -> bool:
        """Wait (up to ``seconds`` in all) until every subscriber has acknowledged every
        sample played on a reliable topic; False (and a warning) if some had not."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + seconds
        late = [topic for topic, pub in self._all_publishers().items()
                if not pub.wait_for_all_acked(Duration(
                    nanoseconds=max(0, round((deadline - time.monotonic()) * 1e9))))]
        if late:
            self.get_logger().warning(f"not every subscriber acknowledged {', '.join(late)} "
                                      f"within {seconds} s")
        return not late

    def _play_once(self) -> None:
        rate = self.options.rate
        tick_ns = round(1e9 * rate / self.options.clock_hz) if self.options.clock_hz else None
        start = time.monotonic()
        first: int | None = None
        tick = 0
        for message in reader.read_raw(self.bag, list(self.publishers_by_topic)):
            if first is None:
                first = message.log_time_ns
            due_ns = message.log_time_ns - first
            while True:
                played_ns = (time.monotonic() - start) * rate * 1e9  # bag time since t_0
                if tick_ns is not None:
                    # Every tick due by now, in time order: none later than this message.
                    while tick * tick_ns <= min(played_ns, due_ns):
                        self._publish_clock(first + tick * tick_ns)
                        tick += 1
                if played_ns >= due_ns:
                    break
                wake_ns = due_ns if tick_ns is None else min(due_ns, tick * tick_ns)
                self._spin_for(min((wake_ns - played_ns) / rate / 1e9, 0.05))
            self.publishers_by_topic[message.topic].publish(message.data)
            self.published += 1

    def _publish_clock(self, stamp_ns: int) -> None:
        assert self.clock_pub is not None
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
        self.clock_pub.publish(msg)
