"""The step barrier: with ``colcos-arena --wait-for-recorder``, a lockstep step is over only
once the recorder has every message of it.

The arena counts every message it publishes and every wheel command it takes, per topic;
once every robot has answered step k it sends these counts to the recorder
(``names.STEP_SENT``) and goes on to step k+1 only when the recorder confirms
(``names.STEP_RECORDED``) that it has taken at least as many messages on each of those
topics. A confirmation carries the sum of the counts it confirms: counts only grow, so a sum
at least that of the request answers it. The request is sent again every ``resend_s`` (a
request or an answer sent across a discovery race is lost); a recorder silent for
``timeout_s`` is no longer waited for (an error for the log), and is waited for again once a
confirmation of it arrives. Wall times are arguments (``now``, seconds on one monotonic
clock).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass

from colcos_arena.node.effects import AskRecorder, Effect, Level, Log

_RESEND_S = 0.25  # the request again this often while the recorder has not confirmed it


class Wait(enum.Enum):
    """What the barrier's watchdog found."""

    WAIT = "wait"  # the recorder has not confirmed yet
    RESEND = "resend"  # send the request again
    LOSE = "lose"  # the recorder missed its deadline: go on without it


@dataclass(frozen=True)
class Request:
    """The counts to confirm, per topic, and their sum (what a confirmation echoes)."""

    counts: tuple[tuple[str, int], ...]
    total: int


class StepBarrier:
    """Counts what the arena sent and took, and waits for the recorder to confirm it."""

    def __init__(self, topics: Iterable[str], *, timeout_s: float,
                 resend_s: float = _RESEND_S) -> None:
        self.counts = dict.fromkeys(topics, 0)
        self.timeout_s = timeout_s
        self.resend_s = resend_s
        self.request: Request | None = None  # the request being waited for
        self.asked_at = 0.0
        self.resent = 0  # times the pending request was sent again
        self.confirmed = 0  # the largest total the recorder confirmed
        self.lost = False  # not waited for (it missed a deadline, and has not come back)
        self.losses = 0  # deadlines the recorder missed over the trial

    def count(self, topic: str) -> None:
        """One message sent or taken on ``topic`` (one of the topics it was built with)."""
        self.counts[topic] += 1

    @property
    def waiting(self) -> bool:
        """A request is out and not confirmed yet."""
        return self.request is not None

    def ask(self, now: float) -> Request | None:
        """The request to send at ``now`` (it is then waited for), or None when the
        recorder is not waited for (lost) or has confirmed these counts already."""
        request = Request(tuple(self.counts.items()), sum(self.counts.values()))
        if self.lost or request.total <= self.confirmed:
            self.request = None
            return None
        self.request = request
        self.asked_at = now
        self.resent = 0
        return request

    def confirm(self, total: int) -> bool:
        """The recorder confirmed counts summing to ``total``: True if that answers the
        pending request (the step can go on). A lost recorder is waited for again."""
        self.confirmed = max(self.confirmed, total)
        self.lost = False
        if self.request is not None and self.confirmed >= self.request.total:
            self.request = None
            return True
        return False

    def check(self, now: float) -> Wait:
        """The watchdog at ``now``, while a request is pending."""
        if self.request is None:
            return Wait.WAIT
        waited = now - self.asked_at
        if waited > self.timeout_s:
            self.request = None
            self.lost = True
            self.losses += 1
            return Wait.LOSE
        if waited >= (self.resent + 1) * self.resend_s:
            self.resent += 1
            return Wait.RESEND
        return Wait.WAIT

    def asked(self, now: float, stamp: int) -> list[Effect]:
        """:meth:`ask` at ``now`` for the step stamped ``stamp`` (ns), as the effect to carry
        out (none: nothing to wait for)."""
        request = self.ask(now)
        return [] if request is None else [AskRecorder(request.counts, stamp)]

    def watch(self, now: float, stamp: int) -> tuple[bool, list[Effect]]:
        """While a request of the step stamped ``stamp`` is out: send it again, or give up
        on the recorder (an error for the log); True if given up on (the step may go on)."""
        request = self.request
        if request is None:
            return False, []
        wait = self.check(now)
        if wait is Wait.RESEND:
            return False, [AskRecorder(request.counts, stamp)]
        if wait is Wait.LOSE:
            return True, [Log(Level.ERROR, (
                f"the recorder did not confirm t = {stamp / 1e9:.3f} s within "
                f"{self.timeout_s} s: no longer waited for (the bag may miss messages)"))]
        return False, []
