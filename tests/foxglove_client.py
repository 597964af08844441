"""A Foxglove WebSocket client for tests (subprotocol ``foxglove.sdk.v1``, the websockets
package): the server's info, its channels as they come and go, subscribed messages."""

from __future__ import annotations

import base64
import json
import struct
import time
from collections.abc import Callable
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 1, 2


class FoxgloveClient:
    """One connection; ``poll`` reads until a condition holds."""

    def __init__(self, url: str, timeout: float = 10.0) -> None:
        # legacy=True: a connection held by this object, not a `with` block.
        self.ws: ClientConnection = connect(url, subprotocols=[SUBPROTOCOL],
                                            open_timeout=timeout, max_size=None, legacy=True)
        self.server_info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}  # topic: the advertised channel
        self.gone: list[str] = []  # topics unadvertised, in order
        self.subscriptions: dict[int, str] = {}  # subscription id: topic
        self.messages: dict[str, list[tuple[int, bytes]]] = {}  # topic: (log time, payload)
        self.times: list[int] = []

    def close(self) -> None:
        self.ws.close()

    def subscribe(self, topic: str) -> None:
        sub = len(self.subscriptions) + 1
        self.subscriptions[sub] = topic
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub, "channelId": self.channels[topic]["id"]}]}))

    def poll(self, until: Callable[[], bool], timeout: float) -> bool:
        """Read the server's messages until ``until()`` holds or ``timeout`` s pass."""
        deadline = time.monotonic() + timeout
        while not until():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                self._take(self.ws.recv(timeout=min(left, 0.5)))
            except TimeoutError:
                continue
            except ConnectionClosed:
                return until()
        return True

    def _take(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "advertise":
                for channel in msg["channels"]:
                    self.channels[channel["topic"]] = channel
            elif msg["op"] == "unadvertise":
                for topic, channel in list(self.channels.items()):
                    if channel["id"] in msg["channelIds"]:
                        del self.channels[topic]
                        self.gone.append(topic)
            return
        if frame[0] == MESSAGE_DATA:
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self.subscriptions[sub]
            self.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))
        elif frame[0] == TIME:
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])


def protobuf_class(channel: dict[str, Any]) -> Any:
    """The message class of a protobuf channel, built from its advertised schema."""
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
