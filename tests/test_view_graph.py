"""Which topics a viewer shows (colcos_view.graph, no ROS)."""

from __future__ import annotations

from colcos_view import graph

POSE = "geometry_msgs/msg/PoseStamped"
GRAPH = [("/robot_1/tracked_pose", [POSE]), ("/arena/_step_sent", ["std_msgs/msg/UInt64"]),
         ("/robot_1/wheel_cmd", ["sensor_msgs/msg/JointState"]),
         ("/twice", ["std_msgs/msg/String", "std_msgs/msg/Int32"])]


def test_hidden_names() -> None:
    assert [graph.hidden(t) for t in ("/arena/_step_sent", "/_x", "/a/b", "/a_b/c_")] == [
        True, True, False, False]


def test_topics_with_a_publisher_and_one_type_appear() -> None:
    publishers = {"/robot_1/tracked_pose": 1, "/arena/_step_sent": 1, "/twice": 2}
    got = graph.changes({}, GRAPH, lambda t: publishers.get(t, 0))
    assert got == graph.Changes({"/robot_1/tracked_pose": POSE}, (),
                                {"/twice": ("std_msgs/msg/String", "std_msgs/msg/Int32")})
    shown = graph.changes({}, GRAPH, lambda t: publishers.get(t, 0), show_hidden=True)
    assert list(shown.appeared) == ["/arena/_step_sent", "/robot_1/tracked_pose"]


def test_a_topic_goes_with_its_last_publisher_and_a_new_type_replaces_the_old() -> None:
    shown = {"/robot_1/tracked_pose": POSE, "/robot_1/wheel_cmd": "std_msgs/msg/Empty"}
    got = graph.changes(shown, GRAPH, lambda t: 1)
    assert got.gone == ("/robot_1/wheel_cmd",)
    assert got.appeared == {"/robot_1/wheel_cmd": "sensor_msgs/msg/JointState"}
    assert graph.changes(shown, [], lambda t: 1) == graph.Changes(
        {}, ("/robot_1/tracked_pose", "/robot_1/wheel_cmd"), {})
