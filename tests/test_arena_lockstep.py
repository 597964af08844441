"""The arena's lockstep protocol without ROS: waiting, resends, deadlines, loss and rejoin,
and the recorder as a member of the barrier.

Wall times are multiples of 1/8 s, exact in binary, so the deadlines' edges are exact.
"""

from __future__ import annotations

import numpy as np

from colcos_arena.node.answers import _RESEND_S, Answers, Deadline, Fit, Loss
from colcos_arena.node.step_barrier import Request, StepBarrier, Wait
from colcos_interfaces_py.world import Timing

DT_NS = 200_000_000
ALL = np.ones(2, dtype=bool)


def answers(n: int = 2, **kwargs: object) -> Answers:
    kwargs = {"response_timeout_s": 0.5, "startup_timeout_s": 1.0, **kwargs}
    steps = Answers(n, **kwargs)  # type: ignore[arg-type]
    steps.start(0.0)
    return steps


def test_resend_schedule_is_a_quarter_second() -> None:
    assert _RESEND_S == 0.25


def test_a_step_completes_with_the_last_answer() -> None:
    steps = answers()
    steps.published(0, ALL, 0.0)
    assert steps.answer(1) is False
    assert steps.answer(1) is False  # a repeat changes nothing
    assert steps.answer(0) is True
    assert steps.answered.tolist() == [True, True]
    assert steps.ever_answered.tolist() == [True, True]


def test_a_robot_that_never_answers_is_resent_to_then_lost_after_the_startup_timeout() -> None:
    steps = answers()
    steps.published(0, ALL, 0.0)
    assert steps.answer(0) is False
    found = {j / 8: steps.check(j / 8) for j in range(1, 10)}
    resend = Deadline(resend=(1,))
    assert found == {
        0.125: Deadline(), 0.25: resend, 0.375: Deadline(), 0.5: resend,
        0.625: Deadline(),  # past response_timeout_s, but it never answered: 1 s for it
        0.75: resend, 0.875: Deadline(), 1.0: resend,  # exactly 1 s: not yet lost
        1.125: Deadline(lose=(Loss(1, 1.0),), complete=True),
    }
    assert (steps.resent, steps.resends) == (4, 4)
    assert steps.lost_stamp.tolist() == [-1, 0]


def test_a_late_watchdog_resends_once_and_the_schedule_restarts_each_step() -> None:
    steps = answers()
    steps.published(0, ALL, 0.0)
    assert steps.check(0.375) == Deadline(resend=(0, 1))
    assert steps.check(0.375) == Deadline()
    assert steps.check(0.5) == Deadline(resend=(0, 1))
    assert (steps.resent, steps.resends) == (2, 4)
    steps.published(0, ALL, 0.625)  # readings of the same step again: a new schedule
    assert steps.resent == 0
    assert steps.check(0.75) == Deadline()
    assert steps.check(0.875) == Deadline(resend=(0, 1))
    assert steps.resends == 6


def test_a_robot_that_answered_before_is_lost_after_the_response_timeout() -> None:
    steps = answers()
    steps.published(0, ALL, 0.0)
    steps.answer(0)
    assert steps.answer(1) is True
    steps.published(DT_NS, ALL, 10.0)
    steps.answer(0)
    assert steps.check(10.25) == Deadline()  # no resend: it answered before
    assert steps.check(10.5) == Deadline()  # exactly the deadline: not yet
    assert steps.check(10.625) == Deadline(lose=(Loss(1, 0.5),), complete=True)
    assert steps.lost_stamp.tolist() == [-1, DT_NS]
    assert steps.resends == 0


def test_a_late_answer_to_the_lost_stamp_is_dropped_and_a_newer_one_rejoins() -> None:
    steps = answers()
    steps.published(0, ALL, 0.0)
    steps.answer(0)
    steps.answer(1)
    steps.published(DT_NS, ALL, 1.0)
    steps.answer(0)
    steps.check(1.625)  # robot 1 lost at DT_NS
    steps.published(2 * DT_NS, np.array([True, False]), 2.0)
    assert steps.answered.tolist() == [False, True]  # the lost robot is not waited for
    assert steps.rejoin(1, DT_NS, 2.125) is False
    assert steps.heard_at.tolist() == [0.0, 0.0]
    assert steps.rejoin(1, 2 * DT_NS, 2.25) is True
    assert steps.heard_at.tolist() == [0.0, 2.25]
    assert steps.fit(2 * DT_NS) is Fit.CURRENT
    assert steps.fit(DT_NS + 1) is Fit.WRONG  # rejoins, but answers no reading of ours
    assert steps.answer(1) is False  # robot 0 has not answered this step yet
    assert steps.answer(0) is True


def test_every_robot_lost_in_one_step() -> None:
    steps = answers(3)
    every = np.ones(3, dtype=bool)
    steps.published(0, every, 0.0)
    for i in range(3):
        steps.answer(i)
    steps.published(DT_NS, every, 5.0)
    assert steps.check(5.625) == Deadline(
        lose=(Loss(0, 0.5), Loss(1, 0.5), Loss(2, 0.5)), complete=True)
    assert steps.lost_stamp.tolist() == [DT_NS] * 3
    # The next step waits for no one, yet completes only at the response deadline.
    steps.published(2 * DT_NS, np.zeros(3, dtype=bool), 6.0)
    assert steps.check(6.5) == Deadline()
    assert steps.check(6.625) == Deadline(complete=True)


def test_one_robot() -> None:
    steps = answers(1)
    one = np.ones(1, dtype=bool)
    steps.published(0, one, 0.0)
    assert steps.check(0.25) == Deadline(resend=(0,))
    assert steps.answer(0) is True
    steps.published(DT_NS, one, 1.0)
    assert steps.check(1.625) == Deadline(lose=(Loss(0, 0.5),), complete=True)


def test_lockstep_rejects_every_stamp_but_the_latest() -> None:
    steps = answers()
    steps.published(3 * DT_NS, ALL, 0.0)
    assert [steps.fit(s * DT_NS) for s in (2, 3, 4)] == [Fit.WRONG, Fit.CURRENT, Fit.WRONG]


def test_realtime_takes_older_stamps_as_late_and_waits_for_no_answer() -> None:
    steps = answers(timing=Timing.REALTIME)
    steps.published(3 * DT_NS, ALL, 0.0)
    assert [steps.fit(s * DT_NS) for s in (2, 3, 4)] == [Fit.LATE, Fit.CURRENT, Fit.WRONG]
    assert steps.answer(0) is False
    assert steps.answer(1) is False
    assert steps.answered.tolist() == [False, False]


def test_realtime_loses_a_robot_silent_for_the_response_timeout_from_the_start() -> None:
    steps = answers(timing=Timing.REALTIME)  # started at 0; never answered: no 1 s grace
    steps.published(DT_NS, ALL, 0.125)
    steps.heard(0, 0.25)
    assert steps.silent(0.5, ALL) == ()  # exactly 0.5 s silent: not yet
    assert steps.silent(0.625, ALL) == (1,)
    assert steps.lost_stamp.tolist() == [-1, DT_NS]
    responsive = np.array([True, False])
    assert steps.silent(0.75, responsive) == ()
    assert steps.silent(0.875, responsive) == (0,)
    assert steps.silent(5.0, np.zeros(2, dtype=bool)) == ()  # the lost are not lost again


STARTUP_S = 4.0


def test_rig_mode_gives_a_robot_the_startup_timeout_until_it_first_answers() -> None:
    # Its readings come from the bridge, which passes them once it hears the start.
    steps = answers(timing=Timing.REALTIME, check_stamps=False, startup_timeout_s=STARTUP_S)
    steps.published(DT_NS, ALL, 0.0)
    assert steps.limits_s().tolist() == [STARTUP_S, STARTUP_S]
    steps.heard(0, 3.0)
    assert steps.limits_s().tolist() == [0.5, STARTUP_S]
    assert steps.silent(3.5, ALL) == ()
    assert steps.silent(3.625, ALL) == (0,)  # 0.5 s after its first answer
    robot_1_left = np.array([False, True])
    assert steps.silent(STARTUP_S, robot_1_left) == ()  # exactly the start-up time-out
    assert steps.silent(STARTUP_S + 0.125, robot_1_left) == (1,)


def test_rig_mode_stamps_are_the_robots_own() -> None:
    steps = answers(timing=Timing.REALTIME, check_stamps=False)
    steps.published(3 * DT_NS, ALL, 0.0)
    assert [steps.fit(s * DT_NS) for s in (2, 3, 4)] == [Fit.CURRENT] * 3
    steps.silent(1.125, ALL)  # both lost at 3 * DT_NS (never answered: the 1 s start-up)
    assert steps.rejoin(0, 0, 1.125) is True
    assert steps.heard_at.tolist() == [1.125, 0.0]


# --- the recorder in the barrier (colcos_arena.node.step_barrier) --------------------------
TOPICS = ("/clock", "/robot_1/colour_sensors", "/robot_1/wheel_cmd")


def barrier(**kwargs: float) -> StepBarrier:
    return StepBarrier(TOPICS, **{"timeout_s": 0.5, **kwargs})


def test_a_step_waits_for_the_recorder_to_confirm_every_count() -> None:
    gate = barrier()
    for topic in ("/clock", "/robot_1/colour_sensors", "/robot_1/wheel_cmd",
                  "/robot_1/colour_sensors"):  # a resent reading counts twice
        gate.count(topic)
    request = gate.ask(0.0)
    assert request == Request((("/clock", 1), ("/robot_1/colour_sensors", 2),
                               ("/robot_1/wheel_cmd", 1)), 4)
    assert gate.waiting
    assert gate.confirm(3) is False and gate.waiting  # an older request's answer
    assert gate.confirm(4) is True and not gate.waiting
    assert gate.ask(0.125) is None  # nothing new since: nothing to wait for
    gate.count("/clock")
    assert gate.ask(0.25) == Request((("/clock", 2), ("/robot_1/colour_sensors", 2),
                                      ("/robot_1/wheel_cmd", 1)), 5)
    assert gate.confirm(9) is True  # a newer request's answer answers this one too


def test_an_unconfirmed_request_is_sent_again_then_the_recorder_is_lost_until_it_answers() -> None:
    gate = barrier(resend_s=0.25)
    gate.count("/clock")
    gate.ask(1.0)
    assert [gate.check(t) for t in (1.125, 1.25, 1.375, 1.5)] == [
        Wait.WAIT, Wait.RESEND, Wait.WAIT, Wait.RESEND]
    assert gate.check(1.625) is Wait.LOSE
    assert (gate.lost, gate.losses, gate.waiting) == (True, 1, False)
    gate.count("/clock")
    assert gate.ask(2.0) is None  # lost: steps go on without it
    assert gate.check(2.0) is Wait.WAIT
    assert gate.confirm(1) is False and gate.lost is False  # it answers again
    gate.count("/clock")
    assert gate.ask(2.5) == Request((("/clock", 3), ("/robot_1/colour_sensors", 0),
                                     ("/robot_1/wheel_cmd", 0)), 3)
    assert gate.confirm(3) is True
