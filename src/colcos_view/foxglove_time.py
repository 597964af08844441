"""The time ``colcos-foxglove`` gives its clients (plain, no ROS): every message's log time and
every time broadcast.

A Foxglove client's time only moves forward, so one source serves a client for its whole
connection, decided once from the graph:

- sim time (:attr:`TimeSource.SIM`) as soon as a ``/clock`` publisher is on the graph (a
  lockstep arena, ``colcos-bag play --clock``, a bag with its ``/clock``): the latest
  ``/clock`` time, and nothing before the first ``/clock`` message;
- the wall time (:attr:`TimeSource.WALL`) once the graph has had topics for WALL_AFTER_S
  without a ``/clock`` publisher (real-time timing, the rig, a bag played without its clock:
  their stamps are wall times, or recorded ones that no clock matches).

Until a time is known (undecided, or sim time before the first ``/clock``) the bridge sends
nothing timed: no broadcast, no message. It holds each topic's latest message and logs it at
the first time (the transient-local screen and status, published before the first step, are
not sent again); older ones are dropped, as they would be in a client's backlog.
"""

from __future__ import annotations

from enum import Enum

# A process's topics are discovered within a few seconds of each other on localhost
# (0.05-2.7 s measured), so a graph that shows topics this long without a /clock publisher
# has none.
WALL_AFTER_S = 5.0


class TimeSource(Enum):
    """Where the clients' time comes from."""

    SIM = "sim time from /clock"
    WALL = "the wall time (no /clock publisher on the graph)"


class BridgeTime:
    """The clients' time source and current time (module docstring)."""

    def __init__(self, wall_after_s: float = WALL_AFTER_S,
                 source: TimeSource | None = None) -> None:
        """``source``: given by who knows the graph (``colcos-foxglove --time``, as deploy.sh
        passes it from the trial's timing); None: decided from the graph."""
        self.wall_after_s = wall_after_s
        self.source: TimeSource | None = source
        self.sim_ns: int | None = None  # the latest /clock time (sim time)
        self.topics_since: float | None = None  # when the graph first had a topic (s)

    def graph(self, now_s: float, *, topics: bool, clock_publisher: bool) -> TimeSource | None:
        """A look at the graph at steady time ``now_s``: ``topics``, whether it has a topic
        with a publisher other than the bridge; ``clock_publisher``, whether one is
        ``/clock``'s. The source, if this look decides it."""
        if self.source is not None:
            return None
        if clock_publisher:
            self.source = TimeSource.SIM
            return self.source
        if not topics:
            return None
        if self.topics_since is None:
            self.topics_since = now_s
        if now_s - self.topics_since >= self.wall_after_s:
            self.source = TimeSource.WALL
            return self.source
        return None

    def clock(self, sim_ns: int) -> bool:
        """A ``/clock`` message's time; True when it is the first time known (sim time)."""
        if self.source is None:
            self.source = TimeSource.SIM
        if self.source is not TimeSource.SIM:
            return False
        first = self.sim_ns is None
        self.sim_ns = sim_ns
        return first

    def now(self, wall_ns: int) -> int | None:
        """The clients' time (ns) at wall time ``wall_ns``; None while none is known."""
        if self.source is TimeSource.WALL:
            return wall_ns
        return self.sim_ns
