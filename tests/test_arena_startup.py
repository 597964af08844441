"""The arena's start-up barrier without ROS: who counts as a robot that is there, which
topics still wait for listeners, and when the trial starts, warns or times out."""

from __future__ import annotations

from colcos_arena.node.startup import (
    _LISTENER_GRACE_S,
    Action,
    Barrier,
    Decision,
    Topic,
    absent_listeners,
    commander_listens,
    unmatched_topics,
)

ROBOT = ("colcos_robot", "/robot_1")
RECORDER = ("colcos_bag_recorder", "/")
MISSING = ("start-up timeout after 60.0 s: missing robots robot_2, robot_3 (no matching "
           "colour_sensors/proximity subscription or wheel_cmd publisher)")
WARNING = ("starting although listeners of /clock (and 1 more topics) are not matched: they "
           "may miss the first messages")


def test_the_commander_must_listen_and_every_listener_be_matched() -> None:
    commanders = {ROBOT}
    sensors = "/robot_1/colour_sensors"
    assert commander_listens(commanders, Topic(sensors, (ROBOT, RECORDER), 2)) is True
    assert commander_listens(commanders, Topic(sensors, (ROBOT, RECORDER), 1)) is False
    assert commander_listens(commanders, Topic(sensors, (RECORDER,), 1)) is False
    assert commander_listens(commanders, Topic(sensors, (), 0)) is False
    assert commander_listens(set(), Topic(sensors, (ROBOT,), 1)) is False
    # The same node name in another namespace is another node.
    assert commander_listens(commanders, Topic(sensors, (("colcos_robot", "/robot_2"),), 1)) \
        is False


def test_unmatched_topics_name_unmatched_listeners_and_absent_wait_for_nodes() -> None:
    topics = [Topic("/clock", (RECORDER,), 0), Topic("/arena/status", (RECORDER,), 1),
              Topic("/pheromone_image", (), 0)]
    assert unmatched_topics(topics, ()) == ["/clock"]
    assert unmatched_topics(topics, ("colcos_bag_recorder",)) == ["/clock", "/pheromone_image"]
    assert unmatched_topics(topics, ("other",)) == [t.name for t in topics]
    assert unmatched_topics([], ("other",)) == []


def test_the_trial_starts_once_every_robot_is_there_and_every_listener_matched() -> None:
    barrier = Barrier(created_at=100.0, startup_timeout_s=60.0)
    assert barrier.check(101.0, ["robot_1"], []) == Decision(Action.WAIT)
    assert barrier.check(102.0, [], []) == Decision(Action.START)
    assert barrier.robots_ready_at == 102.0


def test_missing_robots_time_out_after_the_startup_timeout_with_their_names() -> None:
    barrier = Barrier(created_at=100.0, startup_timeout_s=60.0)
    missing = ["robot_2", "robot_3"]
    assert barrier.check(160.0, missing, []) == Decision(Action.WAIT)  # exactly 60 s
    assert barrier.check(160.125, missing, []) == Decision(Action.TIME_OUT, MISSING)


def test_rig_mode_times_out_with_its_own_reason() -> None:
    barrier = Barrier(created_at=0.0, startup_timeout_s=5.0, rig=True)
    assert barrier.check(5.5, ["robot_1"], []) == Decision(
        Action.TIME_OUT, "start-up timeout after 5.0 s: missing robots robot_1 (no wheel_cmd "
        "publisher or no tracked_pose yet)")


def test_unmatched_listeners_get_a_grace_then_the_trial_starts_with_a_warning() -> None:
    assert _LISTENER_GRACE_S == 3.0
    barrier = Barrier(created_at=0.0, startup_timeout_s=5.0)
    unmatched = ["/clock", "/arena/status"]
    assert barrier.check(4.0, [], unmatched) == Decision(Action.WAIT)
    # Once the robots are there, the start-up timeout no longer applies.
    assert barrier.check(6.875, [], unmatched) == Decision(Action.WAIT)
    assert barrier.check(7.0, [], unmatched) == Decision(Action.START_UNMATCHED, WARNING)


def test_listeners_matched_within_the_grace_start_without_a_warning() -> None:
    barrier = Barrier(created_at=0.0, startup_timeout_s=60.0)
    assert barrier.check(1.0, [], ["/clock"]) == Decision(Action.WAIT)
    assert barrier.check(2.0, [], []) == Decision(Action.START)


def test_wait_for_listener_nodes_get_the_startup_timeout_as_grace() -> None:
    barrier = Barrier(created_at=0.0, startup_timeout_s=60.0, wait_for=("recorder",))
    unmatched = ["/clock", "/arena/status"]
    assert barrier.check(10.0, [], unmatched) == Decision(Action.WAIT)
    assert barrier.check(69.875, [], unmatched) == Decision(Action.WAIT)
    assert barrier.check(70.0, [], unmatched) == Decision(Action.START_UNMATCHED, WARNING)


def test_the_grace_counts_from_the_first_time_every_robot_was_there() -> None:
    barrier = Barrier(created_at=0.0, startup_timeout_s=60.0)
    assert barrier.check(1.0, [], ["/clock"]) == Decision(Action.WAIT)
    assert barrier.check(2.0, ["robot_1"], []) == Decision(Action.WAIT)
    assert barrier.check(4.0, [], ["/clock", "/arena/status"]) == Decision(
        Action.START_UNMATCHED, WARNING)
    assert barrier.robots_ready_at == 1.0


def test_absent_listeners_are_the_named_nodes_not_subscribed_or_not_matched() -> None:
    bridge = ("serial_bridge", "/")
    assert absent_listeners(Topic("/arena/status", (bridge, RECORDER), 2),
                            ("serial_bridge", "twin")) == ["twin (not subscribed)"]
    assert absent_listeners(Topic("/arena/status", (bridge,), 1), ("serial_bridge",)) == []
    # A listener not matched yet: which one is not known, so every named node is absent,
    # the subscribed ones with the count of listeners not matched.
    assert absent_listeners(Topic("/arena/status", (bridge, RECORDER), 1),
                            ("twin", "serial_bridge")) == [
        "twin (not subscribed)", "serial_bridge (subscribed; 1 of 2 listeners not matched)"]
    assert absent_listeners(Topic("/arena/status", (bridge, RECORDER), 2), ()) == []
    assert absent_listeners(Topic("/arena/status", (), 0), ()) == []


def test_an_absent_status_listener_is_waited_for_then_ends_the_start_up() -> None:
    barrier = Barrier(created_at=0.0, startup_timeout_s=30.0,
                      status_listeners=("serial_bridge",))
    absent = ["serial_bridge (not subscribed)", "twin (subscribed; 1 of 3 listeners not matched)"]
    assert barrier.check(1.0, [], [], absent) == Decision(Action.WAIT)
    assert barrier.check(31.0, [], [], absent) == Decision(Action.WAIT)  # 30 s
    assert barrier.check(31.125, [], [], absent) == Decision(
        Action.TIME_OUT, "start-up timeout after 30.0 s: --wait-for-status-listener nodes not "
        "listening to /arena/status: serial_bridge (not subscribed), twin (subscribed; 1 of 3 "
        "listeners not matched)")


def test_a_status_listener_that_comes_lets_the_trial_start() -> None:
    barrier = Barrier(created_at=0.0, startup_timeout_s=30.0,
                      status_listeners=("serial_bridge",))
    assert barrier.check(1.0, [], [], ["serial_bridge (not subscribed)"]) == Decision(
        Action.WAIT)
    assert barrier.check(20.0, [], [], []) == Decision(Action.START)
    # Other listeners keep their own 3 s grace: a status listener does not lengthen it.
    barrier = Barrier(created_at=0.0, startup_timeout_s=30.0,
                      status_listeners=("serial_bridge",))
    assert barrier.check(1.0, [], ["/clock"], []) == Decision(Action.WAIT)
    assert barrier.check(4.0, [], ["/clock", "/arena/status"], []) == Decision(
        Action.START_UNMATCHED, WARNING)
