"""What a recording missed, per topic, from the publishers' sequence numbers (no rclpy).

Every DDS writer numbers its samples 1, 2, 3, ...; the recorder sees each message's number
(rclpy's ``MessageInfo['publication_sequence_number']``). A gap between two numbers it
received is that many messages published and not recorded (a real-time recorder that fell
behind a keep-last queue, a sample its publisher dropped). A number lower than the last
one is a new writer (a restarted publisher): counting starts again from its first message.
Messages published before the first one received (before the recorder subscribed) and
after the last one are not counted. A topic with several publishers at once, or without
sequence numbers, has no count (``None``).

In the bag's metadata.yaml the counts are ``custom_data`` entries (rosbag2 keeps that
mapping of strings and ``ros2 bag info`` reads it): ``colcos_bag.missed_messages:<topic>``
with the count, or ``unknown``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

KEY_PREFIX = "colcos_bag.missed_messages:"
UNKNOWN = "unknown"


@dataclass
class SequenceTally:
    """One topic's received messages and the gaps in their sequence numbers."""

    received: int = 0
    missed: int = 0
    last: int | None = None  # the last sequence number received
    writers: int = 0  # runs of increasing numbers (a restarted publisher starts one)
    countable: bool = True  # one publisher at a time, and numbers given

    def take(self, sequence: int | None) -> None:
        """One message received with publication sequence number ``sequence``."""
        self.received += 1
        if sequence is None or sequence <= 0:
            self.countable = False
            return
        if self.last is None or sequence <= self.last:
            self.writers += 1
        else:
            self.missed += sequence - self.last - 1
        self.last = sequence

    @property
    def count(self) -> int | None:
        """Messages missed, or None when they cannot be counted."""
        return self.missed if self.countable else None


def custom_data(missed: Mapping[str, int | None]) -> dict[str, str]:
    """The metadata.yaml ``custom_data`` entries of per-topic missed counts."""
    return {f"{KEY_PREFIX}{topic}": UNKNOWN if count is None else str(count)
            for topic, count in sorted(missed.items())}


def from_custom_data(data: Mapping[str, object] | None) -> dict[str, int | None]:
    """Per-topic missed counts from ``custom_data`` (topics without an entry: absent).

    Raises:
        ValueError: an entry is neither a count >= 0 nor ``unknown``.
    """
    out: dict[str, int | None] = {}
    for key, value in (data or {}).items():
        if not str(key).startswith(KEY_PREFIX):
            continue
        topic = str(key)[len(KEY_PREFIX):]
        if str(value) == UNKNOWN:
            out[topic] = None
            continue
        try:
            count = int(str(value))
        except ValueError as err:
            raise ValueError(f"custom_data {key!r}: {value!r} is neither a count nor "
                             f"{UNKNOWN!r}") from err
        if count < 0:
            raise ValueError(f"custom_data {key!r}: count {count} must be >= 0")
        out[topic] = count
    return out
