"""The robots' answers to the arena's readings: who answered this step, resends, deadlines.

Lockstep waits for every robot's answer to the readings stamped t_k. A robot that answered
before has ``response_timeout_s`` for each reading; one that has never answered (its
subscriber may still be matching) has ``startup_timeout_s``, and its readings are sent
again every ``_RESEND_S``. Real time waits for no one: a robot silent for
``response_timeout_s`` of wall time is lost; in rig mode (``check_stamps`` off) one that has
not answered since the start has ``startup_timeout_s``, since its readings come from a
driver (the serial bridge) that passes them once it hears the trial has started. A lost
robot still gets readings; an answer to
one sent after it was lost rejoins it, a late answer to the reading it missed is dropped.
Wall times are arguments (``now``, seconds on one monotonic clock).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from colcos_interfaces_py.world import Timing

_RESEND_S = 0.25  # lockstep: unanswered readings are sent again this often


class Fit(enum.Enum):
    """How a wheel command's stamp fits the readings sent last."""

    CURRENT = "current"  # answers the latest readings (or stamps are not ours to check)
    LATE = "late"  # real time: answers older readings; applied, and counted as late
    WRONG = "wrong"  # answers no reading of ours: rejected


@dataclass(frozen=True)
class Loss:
    """A robot that missed its deadline, and the deadline (s) it missed."""

    robot: int
    limit_s: float


@dataclass(frozen=True)
class Deadline:
    """What the lockstep watchdog found: robots whose readings to send again, robots to
    mark unresponsive, and whether the step is complete (every robot answered or lost)."""

    resend: tuple[int, ...] = ()
    lose: tuple[Loss, ...] = ()
    complete: bool = False


class Answers:
    """The answers of ``n`` robots to the readings the arena sends at each step."""

    def __init__(self, n: int, *, response_timeout_s: float, startup_timeout_s: float,
                 timing: Timing = Timing.LOCKSTEP, check_stamps: bool = True,
                 resend_s: float = _RESEND_S) -> None:
        self.response_timeout_s = response_timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.timing = timing
        self.check_stamps = check_stamps  # rig mode: stamps are the robots' own readings'
        self.resend_s = resend_s
        self.stamp = 0  # of the readings sent last (ns)
        self.published_at = 0.0
        self.answered = np.zeros(n, dtype=bool)
        self.ever_answered = np.zeros(n, dtype=bool)
        self.lost_stamp = np.full(n, -1, dtype=np.int64)  # stamp of the reading it missed
        self.heard_at = np.zeros(n)  # wall time of each robot's last good command
        self.heard_since_start = np.zeros(n, dtype=bool)
        self.resent = 0  # times this step's readings were sent again
        self.resends = 0  # readings sent again over the whole trial

    def start(self, now: float) -> None:
        """The trial starts: every robot's deadline in real time counts from ``now``."""
        self.heard_at[:] = now

    def published(self, stamp: int, responsive: np.ndarray, now: float) -> None:
        """Readings stamped ``stamp`` went out at ``now``; robots not ``responsive`` ``[N]``
        are not waited for."""
        self.stamp = stamp
        self.answered[:] = ~responsive
        self.resent = 0
        self.published_at = now

    def rejoin(self, i: int, stamp: int, now: float) -> bool:
        """Lost robot i sent a command answering ``stamp``: True if it answers a reading sent
        after it was lost (it is back, heard ``now``), False for its late answer (dropped)."""
        if self.check_stamps and stamp <= self.lost_stamp[i]:
            return False
        self.heard_at[i] = now
        return True

    def fit(self, stamp: int) -> Fit:
        """How a command answering ``stamp`` fits the readings sent last."""
        if not self.check_stamps or stamp == self.stamp:
            return Fit.CURRENT
        if self.timing is Timing.REALTIME and stamp < self.stamp:
            return Fit.LATE
        return Fit.WRONG

    def heard(self, i: int, now: float) -> None:
        """Robot i sent a good command answering the latest readings at ``now``."""
        self.heard_at[i] = now
        self.heard_since_start[i] = True

    def answer(self, i: int) -> bool:
        """Lockstep: robot i answered this step; True if every robot now has (real time:
        never, no step waits)."""
        if self.timing is not Timing.LOCKSTEP:
            return False
        self.answered[i] = True
        self.ever_answered[i] = True
        return bool(self.answered.all())

    def check(self, now: float) -> Deadline:
        """Lockstep watchdog at ``now``: first readings to send again, robots past their
        deadline (lost at this stamp, no longer waited for), and whether the step is done."""
        waited = now - self.published_at
        first = ~self.answered & ~self.ever_answered
        resend: tuple[int, ...] = ()
        if first.any() and waited >= (self.resent + 1) * self.resend_s:
            resend = tuple(int(i) for i in np.flatnonzero(first))
            self.resent += 1
            self.resends += len(resend)
        if waited <= self.response_timeout_s:
            return Deadline(resend=resend)
        late = ~self.answered & (self.ever_answered | (waited > self.startup_timeout_s))
        lose = tuple(Loss(int(i), self.response_timeout_s if self.ever_answered[i]
                          else self.startup_timeout_s) for i in np.flatnonzero(late))
        self.lost_stamp[late] = self.stamp
        self.answered[late] = True
        return Deadline(resend=resend, lose=lose, complete=bool(self.answered.all()))

    def limits_s(self) -> np.ndarray:
        """Real time: each robot's allowed silence ``[N]`` (s), as the module says."""
        first = self.startup_timeout_s if not self.check_stamps else self.response_timeout_s
        return np.where(self.heard_since_start, self.response_timeout_s, first)

    def silent(self, now: float, responsive: np.ndarray) -> tuple[int, ...]:
        """Real time at ``now``: ``responsive`` ``[N]`` robots that sent no good command for
        longer than their limit (:meth:`limits_s`); they are lost at the latest stamp."""
        late = (now - self.heard_at > self.limits_s()) & responsive
        self.lost_stamp[late] = self.stamp
        return tuple(int(i) for i in np.flatnonzero(late))
