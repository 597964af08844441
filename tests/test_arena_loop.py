"""The arena's loop without ROS: its phases, the events it takes and the effects it returns,
at exact times (multiples of 1/8 s, exact in binary, so the deadlines' edges are exact)."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

from colcos_arena.node.effects import (AskRecorder, End, Level, Log, Phase, Publish, Resend,
                                       SendStatus, Ticks, WakeIn, WriteResult)
from colcos_arena.node.loop import WATCHDOG_S, Loop
from colcos_interfaces_py import world
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.release import Refusal

DT_NS = 250_000_000  # 4 Hz control
WORLD = {"robots.count": 2, "goals.grid": [2, 1], "trial.control_rate_hz": 4.0,
         "trial.response_timeout_s": 0.5, "trial.startup_timeout_s": 1.0}
TOPICS = ["/clock", "/robot_1/wheel_cmd", "/robot_2/wheel_cmd"]
MISSED = ("the recorder did not confirm t = 0.000 s within 0.5 s: no longer waited for (the "
          "bag may miss messages)")


def loop(**overrides: object) -> Loop:
    """A loop whose start-up began at 0 and whose trial starts at 1 s (its effects dropped)."""
    kwargs = {k: overrides.pop(k) for k in ("wait_for_recorder", "pace") if k in overrides}
    arena = Loop(world.load(None, {**WORLD, **overrides}), created_at=0.0,
                 **kwargs)  # type: ignore[arg-type]
    arena.join_recorder(TOPICS)
    arena.check_startup(1.0, [], clock_ns=7)
    return arena


def kinds(effects: Sequence[object]) -> list[str]:
    return [type(e).__name__ for e in effects]


def test_start_up_waits_for_the_robots_then_starts_the_trial() -> None:
    arena = Loop(world.load(None, WORLD), created_at=0.0)
    opening = arena.opening(0.0)
    assert opening[0] == Log(Level.INFO, "arena: 2 robots, seed 1, lockstep, screen sensing, "
                             "dt 0.25 s, T_out 900.0 s; waiting for robots")
    assert isinstance(opening[1], SendStatus) and opening[1].values["state"] == "waiting"
    assert arena.check_startup(0.5, ["robot_2"]) == []
    assert (arena.phase, arena.missing) == (Phase.STARTING, ["robot_2"])
    effects = arena.check_startup(0.75, [])
    assert kinds(effects) == ["Log", "SendStatus", "Log", "Publish", "Ticks"]
    assert effects[0] == Log(Level.INFO, "all robots present; trial starts")
    assert isinstance(effects[1], SendStatus) and effects[1].values["state"] == "running"
    assert effects[2:] == [
        Log(Level.INFO, "t =     0.0 s  released 0/2  goals 0/2  real-time factor    0.0x"),
        Publish(0), Ticks(WATCHDOG_S)]
    assert (arena.phase, arena.started_at) == (Phase.RUNNING, 0.75)
    assert arena.check_startup(1.0, []) == []  # started once


def test_a_start_up_timeout_writes_the_result_of_the_robots_there_and_ends_with_1() -> None:
    arena = Loop(world.load(None, WORLD), created_at=0.0)
    message = ("start-up timeout after 1.0 s: missing robots robot_2 (no matching "
               "colour_sensors/proximity subscription or wheel_cmd publisher)")
    assert arena.check_startup(1.0, ["robot_2"]) == []
    assert arena.check_startup(1.125, ["robot_2"]) == [
        Log(Level.ERROR, message),
        WriteResult(interrupted=False, wall_s=0.0, real_time_factor=0.0, late_commands=0,
                    resent_readings=0, rejected={}, phase="start-up", stopped=message,
                    present=["robot_1"]), End(1)]
    assert arena.phase is Phase.ENDED
    assert arena.interrupt(1.25) == [Log(Level.WARNING, "interrupted")]  # keeps its result


def test_a_lockstep_step_is_over_with_the_last_answer() -> None:
    arena = loop()
    assert arena.command(0, 1.125, 0, 1.0, 2.0) == []
    assert arena.command(1, 1.25, 0, 3.0, 4.0) == [Publish(DT_NS)]  # step 1 at t = 0.25 s
    assert arena.trial.sim.step == 1
    assert arena.trial.sim.wheels.tolist() == [[[1.0, 2.0], [3.0, 4.0]]]
    assert arena.answers.stamp == DT_NS


def test_a_command_for_another_stamp_is_rejected_and_counted_logging_the_first() -> None:
    arena = loop()
    first = ("rejected robot_1 wheel_cmd stamp 5 ns, expected 0 ns (the reading it "
             "answers)")
    assert arena.command(0, 1.125, 5, 1.0, 1.0) == [Log(Level.WARNING, first)]
    assert arena.command(0, 1.125, 6, 1.0, 1.0) == []
    assert arena.report.rejected == {"wheel_cmd stamp": 2}
    assert arena.trial.commands.tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_a_malformed_command_is_zero_and_answers_the_step() -> None:
    arena = loop()
    arena.command(1, 1.125, 0, 3.0, 4.0)
    arena.trial.commands[0] = (9.0, 9.0)
    err = MessageFormatError("wheel_cmd", "speeds must be finite")
    assert arena.bad_command(0, err, 1.25) == [
        Log(Level.WARNING, "rejected robot_1 wheel_cmd: speeds must be finite"),
        Publish(DT_NS)]
    assert arena.trial.sim.wheels.tolist() == [[[0.0, 0.0], [3.0, 4.0]]]


def test_the_watchdog_resends_first_readings_then_loses_the_silent_robot() -> None:
    arena = loop()
    assert arena.tick(1.125) == []
    assert arena.tick(1.25) == [Resend(0), Resend(1)]  # none answered yet: 0.25 s resend
    arena.command(1, 1.375, 0, 0.0, 0.0)
    assert arena.tick(1.5) == [Resend(0)]
    assert arena.tick(2.0) == [Resend(0)]  # 1 s: robot_1's start-up deadline, not past
    assert arena.tick(2.125) == [
        Resend(0), Log(Level.ERROR, "robot_1 did not answer t = 0.000 s within 1.0 s: marked "
            "unresponsive"), Publish(DT_NS)]
    assert arena.trial.responsive.tolist() == [False, True]
    # Its answer to a reading sent after it was lost rejoins it.
    effects = arena.command(0, 2.25, DT_NS, 0.0, 0.0)
    assert effects == [Log(Level.WARNING, "robot_1 answers again at t = 0.250 s: rejoined "
                           "where it stands")]
    assert arena.trial.responsive.tolist() == [True, True]


def test_a_paced_step_waits_for_its_wall_time_and_takes_no_command_meanwhile() -> None:
    arena = loop(pace=1.0)
    arena.command(0, 1.0, 0, 0.0, 0.0)
    assert arena.command(1, 1.125, 0, 0.0, 0.0) == [WakeIn(125_000_000)]  # due at 1.25 s
    assert arena.phase is Phase.PAUSED
    assert arena.command(0, 1.2, DT_NS, 1.0, 1.0) == []  # between steps: nothing awaited
    assert arena.tick(1.5) == []
    assert arena.wake(1.1875) == [WakeIn(62_500_000)]  # woken early: waits again
    assert arena.wake(1.25) == [Publish(DT_NS)]
    assert arena.phase.value == "running"


def test_with_the_recorder_a_step_is_over_once_it_confirms() -> None:
    arena = loop(wait_for_recorder=True)
    for topic in TOPICS[:2]:  # the node counts what it sends and takes
        arena.counted(topic)
    arena.command(0, 1.0, 0, 0.0, 0.0)
    counts = (("/clock", 1), ("/robot_1/wheel_cmd", 1), ("/robot_2/wheel_cmd", 1))
    arena.counted("/robot_2/wheel_cmd")
    assert arena.command(1, 1.125, 0, 0.0, 0.0) == [AskRecorder(counts, 0)]
    assert (arena.phase, arena.awaits_recorder) == (Phase.CONFIRMING, True)
    assert arena.tick(1.25) == []
    assert arena.tick(1.375) == [AskRecorder(counts, 0)]  # sent again after 0.25 s
    assert arena.recorded(2, 1.4) == []  # not all of it
    assert arena.recorded(3, 1.5) == [Publish(DT_NS)]
    assert arena.phase is Phase.RUNNING


def test_a_recorder_that_does_not_confirm_is_given_up_on_and_waited_for_again() -> None:
    arena = loop(wait_for_recorder=True)
    arena.counted("/clock")
    arena.command(0, 1.0, 0, 0.0, 0.0)
    assert kinds(arena.command(1, 1.0, 0, 0.0, 0.0)) == ["AskRecorder"]
    assert arena.tick(1.625) == [Log(Level.ERROR, MISSED), Publish(DT_NS)]
    assert arena.barrier is not None and arena.barrier.lost
    assert arena.recorded(1, 1.75) == [
        Log(Level.WARNING, "the recorder confirms again at t = 0.250 s: waited for again")]


def test_after_the_end_the_recorder_is_asked_for_the_last_messages() -> None:
    arena = loop(wait_for_recorder=True)
    arena.counted("/clock")
    effects = arena.interrupt(1.5)
    assert kinds(effects) == ["WriteResult", "End", "Log"]
    assert effects[0] == WriteResult(
        interrupted=True, wall_s=0.5, real_time_factor=0.0, late_commands=0,
        resent_readings=0, rejected={}, phase="trial")
    assert arena.linger(1.5) == [AskRecorder((("/clock", 1), ("/robot_1/wheel_cmd", 0),
                                              ("/robot_2/wheel_cmd", 0)), 0)]
    assert arena.awaits_recorder
    assert arena.command(0, 1.5, 0, 0.0, 0.0) == []  # the trial is over
    assert arena.tick(2.125) == [Log(Level.ERROR, MISSED)]
    assert not arena.awaits_recorder


def test_a_referee_end_writes_the_result_and_ends_with_0() -> None:
    arena = loop(**{"trial.t_out_s": 0.25})
    arena.command(0, 1.0, 0, 0.0, 0.0)
    assert arena.tick(1.0625) == []
    arena.command(1, 1.125, 0, 0.0, 0.0)
    effects = arena.command(1, 1.125, 0, 0.0, 0.0)  # step 0's again: rejected, logged
    assert kinds(effects) == ["Log"]
    arena.command(0, 1.25, DT_NS, 0.0, 0.0)
    effects = arena.command(1, 1.5, DT_NS, 0.0, 0.0)  # t = 0.25 s: timed out
    assert kinds(effects) == ["SendStatus", "Log", "WriteResult", "End"]
    assert isinstance(effects[0], SendStatus) and effects[0].values["state"] == "finished"
    assert effects[1:] == [Log(Level.INFO, "t =     0.2 s  released 0/2  goals 0/2  "
                               "real-time factor    0.5x"), WriteResult(
        interrupted=False, wall_s=0.5, real_time_factor=0.5, late_commands=0,
        resent_readings=0, rejected={"wheel_cmd stamp": 1}, phase="trial"), End(0)]
    assert arena.phase is Phase.ENDED
    assert arena.trial.pose_log.trajectory().times.tolist() == [0.0, 0.25]


@pytest.mark.parametrize(("first", "second"), [
    ((None, "robot_1 release at t = 0.0 s: released"),
     (Refusal.ALREADY_RELEASED, "robot_1 release at t = 0.0 s: already released")),
])
def test_a_release_answers_with_the_refusal_and_logs_it(
        first: tuple[Refusal | None, str], second: tuple[Refusal | None, str]) -> None:
    arena = loop()
    assert arena.release(0) == (first[0], [Log(Level.INFO, first[1])])
    assert arena.release(0) == (second[0], [Log(Level.WARNING, second[1])])


def test_real_time_steps_at_each_tick_with_whatever_came_and_loses_the_silent() -> None:
    arena = Loop(world.load(None, {**WORLD, "trial.timing": "realtime"}), created_at=0.0)
    assert arena.check_startup(1.0, [], clock_ns=7)[-2:] == [Publish(7), Ticks(0.25)]
    arena.command(0, 1.125, 7, 1.0, 1.0)
    assert arena.tick(1.25, clock_ns=9) == [Publish(9)]  # robot_2 silent 0.25 s: kept
    assert arena.trial.sim.wheels.tolist() == [[[1.0, 1.0], [0.0, 0.0]]]
    assert arena.command(1, 1.375, 7, 2.0, 2.0) == []  # answers the older reading: late,
    # applied, and no sign of life: only a command answering the latest readings is one
    assert arena.report.late_commands == 1
    assert arena.tick(1.625, clock_ns=11) == [
        Log(Level.ERROR, "robot_2 sent no command for 0.5 s: marked unresponsive"),
        Publish(11)]
