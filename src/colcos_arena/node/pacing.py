"""Lockstep at a pace: a trial never faster than ``pace`` times real time, to watch it live.

Lockstep runs as fast as the robots answer. With a pace X > 0 the step at sim time t starts
no earlier than wall time start + t / X (start: the trial's start); a step that took longer
starts at once. Pacing only delays steps, so the trial is the same one. 0 is no pace. Real
time has no pace: it runs at 1x already. Wall times are arguments (``now``, seconds on one
monotonic clock).
"""

from __future__ import annotations

import math

from colcos_arena.errors import ConfigError
from colcos_interfaces_py.world import Timing

MAX_PACE = 1000.0


def check(pace: float, timing: Timing) -> float:
    """``pace`` if it is one for a trial of this ``timing``.

    Raises:
        ConfigError: not a number in [0, MAX_PACE], or a pace > 0 for a real-time trial.
    """
    if not 0.0 <= pace <= MAX_PACE:  # NaN too
        raise ConfigError(f"pace {pace!r}: expected a number >= 0 and <= {MAX_PACE:g} (times "
                          "real time; 0: as fast as the robots answer)")
    if pace > 0.0 and timing is not Timing.LOCKSTEP:
        raise ConfigError(f"pace {pace!r}: expected lockstep timing; timing "
                          f"{timing.value} runs at real time already")
    return pace


def due(start_s: float, t_s: float, pace: float) -> float:
    """Wall time at which the step at sim time ``t_s`` may start (a ``pace`` > 0)."""
    return start_s + t_s / pace


def wait_ns(start_s: float, t_s: float, pace: float, now: float) -> int:
    """Whole nanoseconds (rounded up) to wait at ``now`` before the step at sim time ``t_s``
    may start; 0 when it may start now or there is no pace (``pace`` 0)."""
    if pace <= 0.0:
        return 0
    return max(0, math.ceil((due(start_s, t_s, pace) - now) * 1e9))
