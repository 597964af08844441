"""The start-up barrier: the trial starts once every robot is there, and other listeners
(a recorder, the ``--wait-for-listener`` and ``--wait-for-status-listener`` nodes) have had a
moment to be matched.

A robot is there when the node publishing its wheel_cmd subscribes to its readings (other
listeners, e.g. a recorder, do not count) and our publishers matched every listener; in rig
mode, when it has a wheel_cmd publisher and a tracked pose. The node reads the graph into
the plain values below; wall times are arguments (``now``, seconds, monotonic).
"""

from __future__ import annotations

import enum
from collections.abc import Collection, Sequence
from dataclasses import dataclass

from colcos_interfaces_py import names

_LISTENER_GRACE_S = 3.0  # start-up: how long to wait for other listeners to be matched

Participant = tuple[str, str]  # (node name, namespace)


@dataclass(frozen=True)
class Topic:
    """What the graph shows of one topic the arena publishes."""

    name: str
    listeners: tuple[Participant, ...]  # every subscription in the graph
    matched: int  # subscriptions our publisher has matched


def commander_listens(commanders: Collection[Participant], topic: Topic) -> bool:
    """A node publishing the robot's wheel_cmd (one of ``commanders``) subscribes to
    ``topic``, and our publisher has matched every listener of it."""
    return (any(p in commanders for p in topic.listeners)
            and topic.matched >= len(topic.listeners))


def unmatched_topics(topics: Sequence[Topic], wait_for: Collection[str]) -> list[str]:
    """Topics with a listener our publisher has not matched yet (e.g. a recorder still in
    discovery: it would miss the first messages), or without a subscription of every
    ``wait_for`` node."""
    return [t.name for t in topics
            if t.matched < len(t.listeners)
            or not {name for name, _ in t.listeners}.issuperset(wait_for)]


def absent_listeners(topic: Topic, nodes: Collection[str]) -> list[str]:
    """The ``nodes`` not yet heard on ``topic``, each as the start-up time-out names it:
    ``NODE (not subscribed)``, or, while a listener of ``topic`` is not matched (which one
    is not known), ``NODE (subscribed; K of L listeners not matched)``."""
    present = {name for name, _ in topic.listeners}
    unmatched = len(topic.listeners) - topic.matched
    return [f"{n} (not subscribed)" if n not in present else
            f"{n} (subscribed; {unmatched} of {len(topic.listeners)} listeners not matched)"
            for n in nodes if n not in present or unmatched > 0]


class Action(enum.Enum):
    """What the barrier decided."""

    WAIT = "wait"
    START = "start"
    START_UNMATCHED = "start unmatched"  # start, with a warning: listeners may miss messages
    TIME_OUT = "time out"  # give up, with an error: the trial fails


@dataclass(frozen=True)
class Decision:
    """The barrier's decision, and the line to log with it (empty for none)."""

    action: Action
    message: str = ""


class Barrier:
    """Decides, at each look at the graph, whether the trial starts."""

    def __init__(self, *, created_at: float, startup_timeout_s: float,
                 wait_for: Collection[str] = (), status_listeners: Collection[str] = (),
                 rig: bool = False, grace_s: float = _LISTENER_GRACE_S) -> None:
        self.created_at = created_at
        self.startup_timeout_s = startup_timeout_s
        self.wait_for = tuple(wait_for)
        self.status_listeners = tuple(status_listeners)
        self.rig = rig
        # Listeners get this long from the moment every robot is there; --wait-for-listener
        # nodes get the start-up timeout.
        self.grace_s = startup_timeout_s if self.wait_for else grace_s
        self.robots_ready_at = 0.0

    def check(self, now: float, missing: Sequence[str], unmatched: Sequence[str],
              absent: Sequence[str] = ()) -> Decision:
        """Decide at ``now``, with the ``missing`` robots, the ``unmatched`` topics and the
        ``absent`` status listeners (both only looked at once no robot is missing).

        A status listener (``--wait-for-status-listener``, e.g. a serial bridge, without
        which the robots get no readings) still absent ``startup_timeout_s`` after every
        robot was there ends the start-up like a missing robot."""
        if not missing:
            if not self.robots_ready_at:
                self.robots_ready_at = now
            if absent:
                if now - self.robots_ready_at <= self.startup_timeout_s:
                    return Decision(Action.WAIT)
                return Decision(Action.TIME_OUT, (
                    f"start-up timeout after {self.startup_timeout_s} s: "
                    f"--wait-for-status-listener nodes not listening to {names.ARENA_STATUS}: "
                    + ", ".join(absent)))
            if unmatched and now - self.robots_ready_at < self.grace_s:
                return Decision(Action.WAIT)  # a moment for other listeners' discovery
            if unmatched:
                return Decision(Action.START_UNMATCHED, (
                    f"starting although listeners of {unmatched[0]} (and "
                    f"{len(unmatched) - 1} more topics) are not matched: they may miss the "
                    "first messages"))
            return Decision(Action.START)
        if now - self.created_at > self.startup_timeout_s:
            return Decision(Action.TIME_OUT, (
                f"start-up timeout after {self.startup_timeout_s} s: missing robots "
                f"{', '.join(missing)} ("
                + ("no wheel_cmd publisher or no tracked_pose yet" if self.rig else
                   "no matching colour_sensors/proximity subscription or wheel_cmd publisher")
                + ")"))
        return Decision(Action.WAIT)
