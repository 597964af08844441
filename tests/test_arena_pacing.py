"""The arena's pace without ROS: when each lockstep step may start, and which paces are refused.

Times are multiples of 1/8 s, exact in binary, so the schedule's values are exact.
"""

from __future__ import annotations

import math

import pytest

from colcos_arena.node.pacing import MAX_PACE, check, due, wait_ns
from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.world import Timing


@pytest.mark.parametrize(("start", "t", "pace", "expected"), [
    (100.0, 0.0, 1.0, 100.0),  # the first step: at the start
    (100.0, 2.5, 1.0, 102.5),  # real time
    (100.0, 2.5, 0.5, 105.0),  # half real time
    (100.0, 2.5, 10.0, 100.25),  # ten times real time
])
def test_a_step_is_due_at_start_plus_its_sim_time_over_the_pace(
        start: float, t: float, pace: float, expected: float) -> None:
    assert due(start, t, pace) == expected


@pytest.mark.parametrize(("now", "expected_ns"), [
    (100.0, 5_000_000_000),  # 2.5 s at half real time, asked at the start
    (103.75, 1_250_000_000),
    (105.0, 0),  # due now
    (105.125, 0),  # a slow step: it starts at once, pacing never makes up for it
    (200.0, 0),
])
def test_the_wait_is_what_is_left_until_the_step_is_due(now: float, expected_ns: int) -> None:
    assert wait_ns(100.0, 2.5, 0.5, now) == expected_ns


def test_the_wait_rounds_up_so_a_step_never_starts_early() -> None:
    start, t, pace = 0.1, 0.3, 3.0  # due 0.2 s, not exact in binary
    now = 0.1 + 1e-10
    waited = wait_ns(start, t, pace, now)
    assert waited >= 1 and now + waited / 1e9 >= due(start, t, pace)
    assert waited == math.ceil((due(start, t, pace) - now) * 1e9)


def test_no_pace_never_waits() -> None:
    assert wait_ns(100.0, 50.0, 0.0, 100.0) == 0


def test_a_schedule_of_steps_at_a_pace_of_two() -> None:
    # dt 0.25 s at 2x real time: one step every 0.125 s of wall time, whenever answered.
    start, dt, pace = 10.0, 0.25, 2.0
    answered_at = [10.0, 10.0625, 10.5, 10.5]  # steps 1..4 answered (wall time)
    starts = [now + wait_ns(start, (k + 1) * dt, pace, now) / 1e9
              for k, now in enumerate(answered_at)]
    assert starts == [10.125, 10.25, 10.5, 10.5]  # step 3's answers came late: no wait


@pytest.mark.parametrize("pace", [0.0, 0.5, 1.0, 10.0, MAX_PACE])
def test_a_lockstep_pace_from_0_to_the_maximum_is_accepted(pace: float) -> None:
    assert check(pace, Timing.LOCKSTEP) == pace


@pytest.mark.parametrize("pace", [-1.0, math.nan, math.inf, MAX_PACE * 2])
def test_a_pace_out_of_range_is_refused_naming_it(pace: float) -> None:
    with pytest.raises(ConfigError) as err:
        check(pace, Timing.LOCKSTEP)
    assert str(err.value) == (f"pace {pace!r}: expected a number >= 0 and <= 1000 (times real "
                              "time; 0: as fast as the robots answer)")


def test_real_time_takes_no_pace() -> None:
    assert check(0.0, Timing.REALTIME) == 0.0
    with pytest.raises(ConfigError) as err:
        check(2.0, Timing.REALTIME)
    assert str(err.value) == ("pace 2.0: expected lockstep timing; timing realtime runs at "
                              "real time already")
