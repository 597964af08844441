"""What ``colcos-foxglove`` was asked for, and the Foxglove server's events as the bridge node
takes them: queued from the server's threads for the node's thread, which a guard condition
wakes (no ROS here)."""

from __future__ import annotations

import queue
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import foxglove
from foxglove.websocket import ChannelView, Client, ClientChannel

from colcos_view.foxglove_time import TimeSource


@dataclass(frozen=True)
class BridgeOptions:
    """What ``colcos-foxglove`` was asked for (its flags)."""

    host: str = "127.0.0.1"
    port: int = 8765
    backlog: int = 32  # messages queued per client before the oldest is dropped
    allow_publish: bool = False
    show_hidden: bool = False
    world: Path | None = None
    scene_rate_hz: float = 10.0
    jpeg_width_px: int = 480
    discovery_period_s: float = 0.5
    time: TimeSource | None = None  # the clients' time source; None: from the graph


class ServerEvents(foxglove.websocket.ServerListener):
    """Queues the server's events for the node's thread and wakes it."""

    def __init__(self, events: queue.SimpleQueue[tuple[Any, ...]], wake: Any) -> None:
        self.events = events
        self.wake = wake

    def _put(self, *event: Any) -> None:
        self.events.put(event)
        self.wake.trigger()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self._put("subscribe", channel.topic)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        self._put("unsubscribe", channel.topic)

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self._put("advertise", client.id, channel.id, channel.topic, channel.encoding,
                  channel.schema_name)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        self._put("unadvertise", client.id, client_channel_id)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        self._put("data", client.id, client_channel_id, data)
