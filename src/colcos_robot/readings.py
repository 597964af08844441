"""Pairing a robot's two sensor messages into readings, each answered once (no rclpy).

A reading is the ``colour_sensors`` and the ``proximity`` message with the same stamp. The
robot answers each reading once:

- a message stamped like the last answered reading is a duplicate and is dropped: the arena
  re-sends a first reading until it is answered, and over one reliable, ordered writer a
  repeat can only come right after its original;
- any other stamp is a new reading. One older than the last answered means the source's
  clock went back (a new trial, a restarted arena, a replay from the start) or the last
  stamp was bogus (a reading from the far future): the pairer follows the new stamps,
  instead of ignoring every reading until the old stamps are passed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Generic, TypeVar

# Unpaired halves kept while their partner is on the way.
KEEP_PENDING = 8

M = TypeVar("M")  # the messages paired (any type; the robot node: Image | LaserScan)


@dataclass
class ReadingPairer(Generic[M]):
    """Pairs messages by stamp; ``add`` returns a complete new reading or None."""

    last: int = -1  # stamp of the last reading handed out (-1: none yet)
    pending: dict[int, dict[str, M]] = field(default_factory=dict)
    clock_jumps: int = 0  # times the stamps went back

    def add(self, stamp: int, kind: str, msg: M) -> tuple[int, dict[str, M]] | None:
        """Take one message; the (stamp, {kind: msg}) of a new complete reading, or None."""
        if stamp == self.last:
            return None
        slot = self.pending.setdefault(stamp, {})
        slot[kind] = msg
        if len(slot) < 2:
            if len(self.pending) > KEEP_PENDING:
                del self.pending[min(self.pending)]
            return None
        if stamp < self.last:  # the stamps went back: a new timeline
            self.clock_jumps += 1
            # Halves that came before this one's first half belong to the old timeline
            # (dicts keep insertion order: the order in which first halves arrived).
            arrived = list(self.pending)
            for old in arrived[:arrived.index(stamp)]:
                del self.pending[old]
        del self.pending[stamp]
        for old in [s for s in self.pending if s < stamp]:
            del self.pending[old]
        self.last = stamp
        return stamp, slot
