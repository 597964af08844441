"""The clients' time of colcos-foxglove (foxglove_time), at exact times, without ROS."""

from __future__ import annotations

from colcos_interfaces_py.world import Timing
from colcos_view.foxglove_main import clients_time
from colcos_view.foxglove_time import WALL_AFTER_S, BridgeTime, TimeSource

WALL = 1_780_000_000_000_000_000  # a wall time (2026), ns


def test_a_clock_publisher_decides_sim_time_and_nothing_is_timed_before_the_first_clock():
    t = BridgeTime()
    assert t.graph(10.0, topics=False, clock_publisher=False) is None
    assert t.now(WALL) is None
    assert t.graph(11.0, topics=True, clock_publisher=True) is TimeSource.SIM
    assert t.graph(100.0, topics=True, clock_publisher=True) is None  # decided once
    assert t.now(WALL) is None  # sim time, no /clock message yet
    assert t.clock(0) is True  # the first step's clock is 0: a time all the same
    assert t.now(WALL) == 0
    assert t.clock(50_000_000) is False
    assert t.now(WALL + 5) == 50_000_000


def test_wall_time_only_after_the_graph_had_topics_without_a_clock_publisher():
    t = BridgeTime()
    assert t.graph(0.0, topics=False, clock_publisher=False) is None
    assert t.graph(100.0, topics=True, clock_publisher=False) is None  # topics from 100 s
    assert t.graph(100.0 + WALL_AFTER_S - 0.001, topics=True, clock_publisher=False) is None
    assert t.now(WALL) is None
    assert t.graph(100.0 + WALL_AFTER_S, topics=True, clock_publisher=False) is TimeSource.WALL
    assert t.now(WALL) == WALL
    # Decided once: a /clock that comes later changes nothing.
    assert t.graph(200.0, topics=True, clock_publisher=True) is None
    assert (t.clock(7), t.now(WALL + 1), t.source) == (False, WALL + 1, TimeSource.WALL)


def test_a_clock_publisher_within_the_wait_decides_sim_time():
    t = BridgeTime(wall_after_s=2.0)
    assert t.graph(0.0, topics=True, clock_publisher=False) is None  # a robot first
    assert t.graph(1.999, topics=True, clock_publisher=True) is TimeSource.SIM  # the arena
    assert t.graph(10.0, topics=True, clock_publisher=False) is None
    assert (t.source, t.now(WALL)) == (TimeSource.SIM, None)


def test_a_given_sim_time_waits_for_its_clock_however_long_the_graph_has_topics():
    t = BridgeTime(source=TimeSource.SIM)
    assert t.graph(0.0, topics=True, clock_publisher=False) is None  # robots, no arena yet
    assert t.graph(60.0, topics=True, clock_publisher=False) is None
    assert (t.source, t.now(WALL)) == (TimeSource.SIM, None)
    assert t.clock(0) is True and t.now(WALL) == 0


def test_a_given_wall_time_is_the_time_from_the_start_and_ignores_a_clock():
    t = BridgeTime(source=TimeSource.WALL)
    assert t.now(WALL) == WALL
    assert t.graph(0.0, topics=True, clock_publisher=True) is None
    assert (t.clock(7), t.now(WALL + 1)) == (False, WALL + 1)


def test_auto_is_the_worlds_timing_and_a_given_time_wins() -> None:
    assert [clients_time("auto", t) for t in (Timing.LOCKSTEP, Timing.REALTIME, None)] == [
        TimeSource.SIM, TimeSource.WALL, None]
    assert [clients_time("sim", t) for t in (Timing.REALTIME, None)] == [TimeSource.SIM] * 2
    assert [clients_time("wall", t) for t in (Timing.LOCKSTEP, None)] == [TimeSource.WALL] * 2
