"""A message storm (hypothesis): thousands of random messages at every input of a running
arena and robot, and both stay alive and keep answering."""

from __future__ import annotations

import json
import signal

from support import BIN
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.task import Future
from rosprobe import _Participant
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger

from colcos_interfaces_py import names
from colcos_runtime import qos

EXAMPLES = 80
PER_EXAMPLE = 40  # messages and calls a batch: 3200 in all

UINT32 = st.integers(0, 2**32 - 1)
INT32 = st.integers(-2**31, 2**31 - 1)
F64 = st.floats(allow_nan=True, allow_infinity=True)
# What a float32 field accepts under ROS_PYTHON_CHECK_FIELDS (its bound is rounded down).
F32 = st.one_of(st.floats(-3.4e38, 3.4e38),
                st.sampled_from([float("nan"), float("inf"), float("-inf")]))
TEXT = st.text(max_size=12)
STAMP = st.one_of(st.tuples(INT32, UINT32),
                  st.tuples(st.integers(0, 100), st.integers(0, 999_999_999)))


def _stamp(msg: object, stamp: tuple[int, int]) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp  # type: ignore[attr-defined]


@st.composite
def wheel_cmds(draw: st.DrawFn) -> JointState:
    msg = JointState()
    _stamp(msg, draw(STAMP))
    msg.name = draw(st.one_of(st.just([names.LEFT_WHEEL, names.RIGHT_WHEEL]),
                              st.lists(TEXT, max_size=4)))
    msg.velocity = draw(st.lists(F64, max_size=4))
    msg.position = draw(st.lists(F64, max_size=2))
    return msg


@st.composite
def colour_readings(draw: st.DrawFn) -> Image:
    msg = Image()
    _stamp(msg, draw(STAMP))
    msg.height, msg.width, msg.step = draw(UINT32), draw(UINT32), draw(UINT32)
    if draw(st.booleans()):
        msg.height, msg.width, msg.step = 1, 4, 32
    msg.encoding = draw(st.one_of(st.just("rgba16"), TEXT))
    msg.is_bigendian = draw(st.integers(0, 255))
    msg.data = draw(st.binary(max_size=48))
    return msg


@st.composite
def proximity_readings(draw: st.DrawFn) -> LaserScan:
    msg = LaserScan()
    _stamp(msg, draw(STAMP))
    msg.angle_min, msg.angle_max, msg.angle_increment = draw(F32), draw(F32), draw(F32)
    msg.range_min, msg.range_max = draw(F32), draw(F32)
    msg.ranges = draw(st.lists(F32, max_size=5))
    msg.intensities = draw(st.lists(F32, max_size=2))
    return msg


@st.composite
def parameters(draw: st.DrawFn) -> Parameter:
    kind = draw(st.sampled_from([ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_INTEGER,
                                 ParameterType.PARAMETER_DOUBLE,
                                 ParameterType.PARAMETER_STRING]))
    value = ParameterValue(type=kind)
    if kind == ParameterType.PARAMETER_BOOL:
        value.bool_value = draw(st.booleans())
    elif kind == ParameterType.PARAMETER_INTEGER:
        value.integer_value = draw(st.integers(-2**63, 2**63 - 1))
    elif kind == ParameterType.PARAMETER_DOUBLE:
        value.double_value = draw(F64)
    else:
        value.string_value = draw(TEXT)
    name = draw(st.one_of(st.sampled_from(["seed", "index", "hold_after_s",
                                           "trial.t_out_s", "use_sim_time"]), TEXT))
    return Parameter(name=name or "x", value=value)


# Each item: (input, message); "reading" is a colour and a proximity message with one stamp
# (the robot pairs them by stamp), "release" and "parameters" items are service calls.
INPUTS = st.one_of(
    st.tuples(st.sampled_from(["robot_1/wheel_cmd", "robot_2/wheel_cmd"]), wheel_cmds()),
    st.tuples(st.just("robot_1/colour_sensors"), colour_readings()),
    st.tuples(st.just("robot_1/proximity"), proximity_readings()),
    st.tuples(st.just("robot_1/reading"), st.tuples(colour_readings(), proximity_readings())),
    st.tuples(st.sampled_from(["robot_1/release", "robot_2/release"]), st.none()),
    st.tuples(st.sampled_from(["arena/parameters", "robot_1/parameters"]),
              st.lists(parameters(), min_size=1, max_size=3)),
)


class Storm(_Participant):
    """Publishes to every input of the arena and of robot_1, and watches both answer."""

    def __init__(self, domain: int) -> None:
        super().__init__("storm", domain)
        node = self.node
        self.pubs = {
            f"{r}/wheel_cmd": node.create_publisher(
                JointState, names.robot_topic(r, names.WHEEL_CMD), qos.COMMAND_QOS)
            for r in ("robot_1", "robot_2")}
        self.pubs["robot_1/colour_sensors"] = node.create_publisher(
            Image, names.robot_topic("robot_1", names.COLOUR_SENSORS), qos.SENSOR_QOS)
        self.pubs["robot_1/proximity"] = node.create_publisher(
            LaserScan, names.robot_topic("robot_1", names.PROXIMITY), qos.SENSOR_QOS)
        self.release = {f"{r}/release": node.create_client(
            Trigger, names.robot_topic(r, names.RELEASE_PHEROMONE)) for r in ("robot_1", "robot_2")}
        self.set_params = {
            "arena/parameters": node.create_client(SetParameters, "/arena/set_parameters"),
            "robot_1/parameters": node.create_client(SetParameters,
                                                     "/robot_1/robot/set_parameters")}
        self.get_params = node.create_client(GetParameters, "/robot_1/robot/get_parameters")
        self.futures: list[Future] = []
        self.sim_time = -1.0
        self.commands = 0  # robot_1's wheel commands seen
        node.create_subscription(
            JointState, names.robot_topic("robot_1", names.WHEEL_CMD), self._on_cmd,
            qos.COMMAND_QOS)
        node.create_subscription(DiagnosticArray, names.ARENA_STATUS, self._on_status,
                                 qos.STATUS_QOS)

    def _on_cmd(self, msg: JointState) -> None:
        self.commands += 1

    def _on_status(self, msg: DiagnosticArray) -> None:
        values = {kv.key: kv.value for kv in msg.status[0].values}
        self.sim_time = float(values["sim_time_s"])

    def ready(self) -> bool:
        return (all(p.get_subscription_count() > 0 for p in self.pubs.values())
                and all(c.service_is_ready() for c in self.release.values())
                and all(c.service_is_ready() for c in self.set_params.values())
                and self.sim_time >= 0)

    def throw(self, batch: list[tuple[str, object]]) -> None:
        """Publish a batch at once; its service calls (a few: within the services' request
        queue depth of 10, beyond which DDS drops requests) must all be answered."""
        calls = len(self.futures)
        for target, msg in batch:
            if target == "robot_1/reading":
                colour, proximity = msg  # type: ignore[misc]
                proximity.header.stamp = colour.header.stamp
                self.pubs["robot_1/colour_sensors"].publish(colour)
                self.pubs["robot_1/proximity"].publish(proximity)
            elif target in self.pubs:
                self.pubs[target].publish(msg)
            elif target in self.release:
                self.futures.append(self.release[target].call_async(Trigger.Request()))
            else:
                self.futures.append(self.set_params[target].call_async(
                    SetParameters.Request(parameters=msg)))
        pending = self.futures[calls:]
        assert self.spin_until(lambda: all(f.done() for f in pending), 30.0), (
            f"{sum(not f.done() for f in pending)} of {len(pending)} calls unanswered")


def test_random_messages_at_every_input_leave_arena_and_robot_alive_and_answering(
        procs, ros_env, tmp_path):
    """robot_3 and robot_4 are left alone: the storm cannot end the trial by stopping all."""
    domain = int(ros_env["ROS_DOMAIN_ID"])
    out = tmp_path / "run"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--out", str(out),
                                  "--set", "robots.count=4", "--set", "trial.timing=realtime",
                                  "--set", "trial.t_out_s=600"])
    robots = [procs.start(f"robot_{i}", [str(BIN / "colcos-robot"), "--ros-args", "-r",
                                         f"__ns:=/robot_{i}"]) for i in (1, 2, 3, 4)]
    storm = Storm(domain)
    thrown = {"n": 0}
    try:
        assert storm.spin_until(storm.ready, 60.0), (
            "arena and robots did not come up:\n" + arena.log_path.read_text()[-2000:])

        # No shrinking (a failure is about the processes, not one message) and the same
        # examples every run, so CI is repeatable; --hypothesis-seed=N explores others.
        @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                  phases=[Phase.generate], suppress_health_check=list(HealthCheck))
        @given(st.lists(INPUTS, min_size=PER_EXAMPLE, max_size=PER_EXAMPLE))
        def throw(batch: list[tuple[str, object]]) -> None:
            storm.throw(batch)
            thrown["n"] += len(batch)
            assert arena.poll() is None and all(r.poll() is None for r in robots)

        throw()
        assert thrown["n"] >= 2000, thrown  # hypothesis may discard an oversized example
        # Every service call was answered (a refusal is an answer).
        answers = [f.result() for f in storm.futures]
        assert all(a is not None for a in answers)
        # Both keep working: sim time advances, robot_1 keeps answering the arena's readings,
        # its parameter service answers, and no parameter was changed by the storm.
        t0, c0 = storm.sim_time, storm.commands
        assert storm.spin_until(lambda: storm.sim_time >= t0 + 2.0
                                and storm.commands >= c0 + 10, 30.0), (t0, storm.sim_time)
        got = storm.get_params.call_async(GetParameters.Request(names=["seed", "index"]))
        assert storm.spin_until(got.done, 10.0)
        assert [v.integer_value for v in got.result().values] == [1, 0]
        set_answers = [r for a in answers if isinstance(a, SetParameters.Response)
                       for r in a.results]
        assert set_answers and not any(r.successful for r in set_answers)
        assert arena.poll() is None and all(r.poll() is None for r in robots)
    finally:
        storm.close()
    arena.send_signal(signal.SIGINT)
    assert arena.wait(timeout=20) == 130, arena.log_path.read_text()[-3000:]  # interrupted
    result = json.loads((out / "result.json").read_text())
    print(f"storm: {thrown['n']} messages and calls; arena rejected "
          f"{result['rejected_messages']}")
    assert result["rejected_messages"].get("wheel_cmd", 0) > 0
    for robot in robots:
        assert robot.poll() is None  # still alive until the fixture stops it
    assert "bad reading, sending zero" in robots[0].log_path.read_text()  # storm got through
    assert "Traceback" not in arena.log_path.read_text()
    assert all("Traceback" not in r.log_path.read_text() for r in robots)
