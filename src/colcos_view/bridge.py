"""``colcos-foxglove``'s node: the ROS graph on a Foxglove WebSocket server.

Like foxglove_bridge, every topic of the graph (``graph.changes``) is advertised as a channel
with its ``ros2msg`` schema while it exists, and forwarded as raw CDR; the node subscribes to
a topic (QoS following its publishers) only while some client subscribes to its channel.
Beside them, channels derived from the scene model (``names.SCENE_CHANNEL``: a
``SceneUpdate``; ``names.TF_CHANNEL``: the robots' ``FrameTransforms``;
``names.SCREEN_JPEG_CHANNEL``: a downscaled JPEG of the screen), at most ``scene_rate_hz``
a second of wall time, computed only while watched, and sent again every DERIVED_REFRESH_S
while nothing changes (see there). The scene follows the tracked poses and
``/arena/status`` but not the wheel commands (a callback each per robot and step, which a
busy deployment feels): a robot shows ``stopped`` only once the arena counts it done.

The server's callbacks come from its own threads: they queue what happened and trigger a
guard condition, and the node's thread does the ROS work. Every message is logged at the
clients' time (``foxglove_time``: sim time from ``/clock``, or the wall time on a graph
without a ``/clock`` publisher; nothing before a time is known), which the server broadcasts
(Foxglove's clock) 5 times a second. New topics are advertised ADVERTISE_BURST a tick (see
there).
"""

from __future__ import annotations

import queue
import time
from collections import Counter
from typing import Any

import foxglove
from foxglove.channels import CompressedImageChannel, FrameTransformsChannel, SceneUpdateChannel
from foxglove.websocket import Capability
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMsg

from colcos_bag.definitions import full_definition
from colcos_bag.messages import message_class
from colcos_interfaces_py import codec, names
from colcos_runtime import qos as rosqos
from colcos_view import foxglove_scene, graph
from colcos_view.feed import SceneFeed, live_scene
from colcos_view.foxglove_events import BridgeOptions, ServerEvents
from colcos_view.foxglove_time import BridgeTime, TimeSource

DEPTH = 10
# Channels advertised a tick (every 0.1 s): the server's per-client control queue is as
# long as the backlog, and a client whose control queue fills is disconnected, so the
# topics of a deployment that appears at once are advertised a few at a time.
ADVERTISE_BURST = 8
TIME_PERIOD_S = 0.2  # the server's clock broadcasts (control messages too)
DERIVED = (names.SCENE_CHANNEL, names.TF_CHANNEL, names.SCREEN_JPEG_CHANNEL)
# The derived channels go out again after this long without a change (wall time), and at
# once to a client that subscribes: a client subscribing after the last change (a paused
# or finished trial) would otherwise see nothing, and one whose backlog overflowed would
# keep a stale screen until the next release.
DERIVED_REFRESH_S = 1.0


class FoxgloveBridge(Node):
    """The bridge (module docstring)."""

    def __init__(self, options: BridgeOptions) -> None:
        super().__init__(names.FOXGLOVE_NODE)
        self.options = options
        self.events: queue.SimpleQueue[tuple[Any, ...]] = queue.SimpleQueue()
        self.wake = self.create_guard_condition(self._drain)
        capabilities = [Capability.Time] + ([Capability.ClientPublish]
                                            if options.allow_publish else [])
        self.server = foxglove.start_server(
            name="colcos", host=options.host, port=options.port, capabilities=capabilities,
            server_listener=ServerEvents(self.events, self.wake), supported_encodings=["cdr"],
            message_backlog_size=options.backlog)
        self.shown: dict[str, str] = {}  # topic: type
        self.channels: dict[str, foxglove.Channel] = {}
        self.subs: dict[str, Subscription] = {}
        self.watchers: Counter[str] = Counter()  # topic: client subscriptions
        self.client_pubs: dict[tuple[int, int], Publisher] = {}
        self.clock_sub: Subscription | None = None
        self.time = BridgeTime(source=options.time)
        if options.time is not None:
            self.get_logger().info(f"clients' time: {options.time.value}")
        self.held: dict[str, bytes] = {}  # topic: its latest message while no time is known
        self.scene_channel = SceneUpdateChannel(names.SCENE_CHANNEL)
        self.tf_channel = FrameTransformsChannel(names.TF_CHANNEL)
        self.jpeg_channel = CompressedImageChannel(names.SCREEN_JPEG_CHANNEL)
        self.feed = SceneFeed(self, live_scene(options.world))
        self.jpeg: tuple[int, Any] | None = None  # (feed.images, its CompressedImage)
        self.derived_sent_at = 0.0  # monotonic time of the last derived messages
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pending: dict[str, str] = {}  # topics to advertise (topic: type)
        self.discovery_timer = self.create_timer(options.discovery_period_s, self.discover,
                                                 clock=steady)
        self.advertise_timer = self.create_timer(0.1, self._advertise_pending, clock=steady)
        self.time_timer = self.create_timer(TIME_PERIOD_S, self._broadcast_time, clock=steady)
        self.scene_timer = self.create_timer(1.0 / options.scene_rate_hz, self._send_scene,
                                             clock=steady)
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{options.host}:{self.server.port} "
            f"(open it in Foxglove: Open connection > Foxglove WebSocket); "
            f"client publishing {'on' if options.allow_publish else 'off'}")
        if options.world is None:
            self.get_logger().info("no --world: the scene shows no goals")
        self.discover()

    @property
    def port(self) -> int:
        return self.server.port

    def discover(self) -> None:
        """Unadvertise the topics that went; queue those that appeared for advertising."""
        own = Counter(pub.topic_name for pub in self.publishers)
        found = graph.changes(
            {**self.shown, **self.pending}, self.get_topic_names_and_types(),
            lambda t: self.count_publishers(t) - own[t],
            show_hidden=self.options.show_hidden)
        for topic in found.gone:
            if self.pending.pop(topic, None) is None:
                self._unadvertise(topic)
        self.pending.update(found.appeared)
        clock = {**self.shown, **self.pending}.get(names.CLOCK) == "rosgraph_msgs/msg/Clock"
        decided = self.time.graph(time.monotonic(), topics=bool(self.shown or self.pending),
                                  clock_publisher=clock)
        if decided is not None:
            self.get_logger().info(f"clients' time: {decided.value}")
            self._release_held()
        elif clock and self.time.source is TimeSource.WALL:
            self.get_logger().warning(
                "a /clock publisher appeared after the wall time was chosen: restart "
                "colcos-foxglove to follow its sim time", throttle_duration_sec=3600.0)
        self._advertise_pending()

    def _advertise_pending(self) -> None:
        """Advertise up to ADVERTISE_BURST queued topics."""
        if not self.pending:
            return
        for topic in list(self.pending)[:ADVERTISE_BURST]:
            self._advertise(topic, self.pending.pop(topic))
        self._follow()

    def _advertise(self, topic: str, typename: str) -> None:
        try:
            definition = full_definition(typename)
        except (OSError, ValueError) as err:
            self.get_logger().warning(f"not advertising {topic}: no definition of {typename} "
                                      f"({err})", throttle_duration_sec=30.0)
            return
        self.shown[topic] = typename
        self.channels[topic] = foxglove.Channel(
            topic, schema=foxglove.Schema(name=typename, encoding="ros2msg",
                                          data=definition.encode()),
            message_encoding="cdr")
        if topic == names.CLOCK and typename == "rosgraph_msgs/msg/Clock":
            self.clock_sub = self.create_subscription(ClockMsg, topic, self._on_clock,
                                                      rosqos.CLOCK_QOS, raw=True)
        if self.watchers[topic] > 0:
            self._subscribe(topic)

    def _unadvertise(self, topic: str) -> None:
        self.shown.pop(topic, None)
        self._unsubscribe(topic)
        channel = self.channels.pop(topic, None)
        if channel is not None:
            channel.close()
        if topic == names.CLOCK and self.clock_sub is not None:
            self.destroy_subscription(self.clock_sub)
            self.clock_sub = None

    def _subscribe(self, topic: str) -> None:
        if topic in self.subs or topic not in self.shown:
            return
        channel = self.channels[topic]
        offers = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]

        def forward(data: bytes) -> None:
            log_time = self.time.now(time.time_ns())
            if log_time is None:
                self.held[topic] = data
            else:
                channel.log(data, log_time=log_time)
        self.subs[topic] = self.create_subscription(
            message_class(self.shown[topic]), topic, forward,
            rosqos.following(offers, DEPTH), raw=True)

    def _unsubscribe(self, topic: str) -> None:
        self.held.pop(topic, None)
        sub = self.subs.pop(topic, None)
        if sub is not None:
            self.destroy_subscription(sub)

    def _on_clock(self, data: bytes) -> None:
        if self.time.clock(codec.stamp_ns(deserialize_message(data, ClockMsg).clock)):
            self._release_held()

    def _release_held(self) -> None:
        """The messages held while no time was known, logged at the first time."""
        log_time = self.time.now(time.time_ns())
        if log_time is None:
            return
        held, self.held = self.held, {}
        for topic, data in held.items():
            if topic in self.subs:
                self.channels[topic].log(data, log_time=log_time)

    def _broadcast_time(self) -> None:
        now = self.time.now(time.time_ns())
        if now is not None:
            self.server.broadcast_time(now)

    def _follow(self) -> None:
        """The scene feed's subscriptions for the derived channels now watched."""
        scene = self.watchers[names.SCENE_CHANNEL] + self.watchers[names.TF_CHANNEL] > 0
        self.feed.follow(self.shown, scene=scene,
                         image=self.watchers[names.SCREEN_JPEG_CHANNEL] > 0, commands=False)

    def _drain(self) -> None:
        """Act on the server's queued events (in the node's thread)."""
        while True:
            try:
                event = self.events.get_nowait()
            except queue.Empty:
                break
            kind = event[0]
            if kind == "subscribe":
                self.watchers[event[1]] += 1
                if event[1] in DERIVED:
                    self._follow()
                    self.derived_sent_at = 0.0  # the current scene to the new client
                else:
                    self._subscribe(event[1])
            elif kind == "unsubscribe":
                topic = event[1]
                self.watchers[topic] = max(0, self.watchers[topic] - 1)
                if self.watchers[topic] == 0:
                    if topic in DERIVED:
                        self._follow()
                    else:
                        self._unsubscribe(topic)
            elif kind == "advertise":
                self._client_advertise(*event[1:])
            elif kind == "unadvertise":
                pub = self.client_pubs.pop((event[1], event[2]), None)
                if pub is not None:
                    self.destroy_publisher(pub)
            elif kind == "data":
                pub = self.client_pubs.get((event[1], event[2]))
                if pub is not None:
                    pub.publish(event[3])

    def _client_advertise(self, client: int, channel: int, topic: str, encoding: str,
                          schema_name: str) -> None:
        """A client's channel becomes a ROS publisher (only with ``allow_publish``; CDR)."""
        if not self.options.allow_publish:
            return
        if encoding != "cdr":
            self.get_logger().warning(f"client {client} advertised {topic} in {encoding!r}: "
                                      "only 'cdr' is published")
            return
        try:
            cls = message_class(schema_name)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f"client {client} advertised {topic} of type "
                                      f"{schema_name!r}, which is not installed")
            return
        self.client_pubs[(client, channel)] = self.create_publisher(cls, topic, DEPTH)

    def _send_scene(self) -> None:
        """The derived channels that are watched, if something changed or they are due
        again (DERIVED_REFRESH_S)."""
        wall = time.monotonic()
        due = wall - self.derived_sent_at >= DERIVED_REFRESH_S
        log_time = self.time.now(time.time_ns())
        if (not (self.feed.changed or due) or not any(self.watchers[c] for c in DERIVED)
                or log_time is None):
            return
        self.feed.changed = False
        self.derived_sent_at = wall
        stamp = self.feed.stamp_ns
        now = self.feed.scene.scene()
        if self.watchers[names.SCENE_CHANNEL]:
            self.scene_channel.log(foxglove_scene.scene_update(now, stamp), log_time=log_time)
        if self.watchers[names.TF_CHANNEL]:
            self.tf_channel.log(foxglove_scene.transforms(now, stamp), log_time=log_time)
        if self.watchers[names.SCREEN_JPEG_CHANNEL] and now.image is not None:
            if self.jpeg is None or self.jpeg[0] != self.feed.images:
                self.jpeg = (self.feed.images, foxglove_scene.jpeg(
                    now.image, self.options.jpeg_width_px, stamp))
                self.jpeg_channel.log(self.jpeg[1], log_time=log_time)
            elif due:  # the same screen again
                self.jpeg_channel.log(self.jpeg[1], log_time=log_time)

    def close(self) -> None:
        self.server.stop()
