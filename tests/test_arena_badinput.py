"""Bad input the arena and the robot must survive: malformed or mis-stamped wheel commands,
refused release calls, and wrong ROS parameters and configuration."""

from __future__ import annotations

import json
import math
from collections.abc import Callable

import yaml
from support import BIN
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    GetParameterTypes,
    ListParameters,
    SetParameters,
)
from rosprobe import FakeRobot, _Participant
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger
from test_system_deployment import write_world

from colcos_interfaces_py import codec, names
from colcos_interfaces_py.release import Refusal
from colcos_runtime import qos

DT = 200_000_000  # ns, the default 5 Hz control period
FAR_WORLD = {  # robots far from their goals: no trial ends by itself before T_out
    "robots": {"count": 2, "poses": [[0.2, 0.2, 0.0], [0.2, 0.6, 0.0]]},
    "goals": {"positions": [[1.0, 0.4], [1.2, 0.4]]},
}
Plan = Callable[[int, int], "list[JointState] | None"]


def joint_state(stamp: int, joint_names: list[str], velocity: list[float]) -> JointState:
    msg = JointState(name=joint_names, velocity=velocity)
    msg.header.stamp = codec.time_msg(stamp)
    return msg


def driving(left: float, right: float) -> Plan:
    return lambda stamp, k: [codec.encode_wheel_cmd(stamp, left, right)]


class Responder(_Participant):
    """Answers each robot's readings (once per stamp) with what its plan returns (None: stay
    silent); records tracked poses, the arena's images and status."""

    def __init__(self, plans: dict[str, Plan], domain: int, image: bool = False) -> None:
        super().__init__("responder", domain)
        self.plans = plans
        self.answered: dict[str, list[int]] = {r: [] for r in plans}
        self.poses: dict[str, dict[int, tuple[float, float, float]]] = {r: {} for r in plans}
        self.images: list[bytes] = []
        self.status: dict[str, str] = {}
        self._seen: dict[tuple[str, str], set[int]] = {}
        self.pubs = {r: self.node.create_publisher(
            JointState, names.robot_topic(r, names.WHEEL_CMD), qos.COMMAND_QOS) for r in plans}
        self.clients = {r: self.node.create_client(
            Trigger, names.robot_topic(r, names.RELEASE_PHEROMONE)) for r in plans}
        # The 1080p image (6 MB over UDP) can crowd out the readings of the same participant
        # past a response timeout: only a participant that needs it subscribes.
        self.subs = [self.node.create_subscription(
            DiagnosticArray, names.ARENA_STATUS, self._on_status, qos.STATUS_QOS)]
        if image:
            self.subs.append(self.node.create_subscription(
                Image, names.PHEROMONE_IMAGE, lambda m: self.images.append(bytes(m.data)),
                qos.PHEROMONE_IMAGE_QOS))
        for r in plans:
            for kind, msg_type in (("colour", Image), ("prox", LaserScan)):
                topic = names.COLOUR_SENSORS if kind == "colour" else names.PROXIMITY
                self._seen[(r, kind)] = set()
                self.subs.append(self.node.create_subscription(
                    msg_type, names.robot_topic(r, topic),
                    lambda m, r=r, kind=kind: self._got(r, kind, m), qos.SENSOR_QOS))
            self.subs.append(self.node.create_subscription(
                PoseStamped, names.robot_topic(r, names.TRACKED_POSE),
                lambda m, r=r: self.poses[r].__setitem__(codec.stamp_ns(m.header.stamp),
                                                         codec.decode_pose(m)), qos.POSE_QOS))

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.status = {kv.key: kv.value for kv in msg.status[0].values}

    def _got(self, robot: str, kind: str, msg: object) -> None:
        stamp = codec.stamp_ns(msg.header.stamp)  # type: ignore[attr-defined]
        self._seen[(robot, kind)].add(stamp)
        if (stamp in self._seen[(robot, "colour")] and stamp in self._seen[(robot, "prox")]
                and stamp not in self.answered[robot]):
            answers = self.plans[robot](stamp, len(self.answered[robot]))
            if answers is None:
                return
            self.answered[robot].append(stamp)
            for answer in answers:
                self.pubs[robot].publish(answer)

    def release(self, robot: str, timeout: float = 10.0) -> Trigger.Response:
        client = self.clients[robot]
        assert client.wait_for_service(timeout_sec=timeout), f"no release service of {robot}"
        future = client.call_async(Trigger.Request())
        assert self.spin_until(future.done, timeout), f"release of {robot} not answered"
        return future.result()


# --- wheel commands ------------------------------------------------------------------------
BAD_COMMANDS: list[tuple[str, Callable[[int], JointState]]] = [
    ("nan", lambda s: joint_state(s, list(names.WHEEL_JOINTS), [math.nan, 1.0])),
    ("inf", lambda s: joint_state(s, list(names.WHEEL_JOINTS), [math.inf, -math.inf])),
    ("wrong names", lambda s: joint_state(s, ["left", "right"], [1.0, 1.0])),
    ("one joint", lambda s: joint_state(s, [names.LEFT_WHEEL], [1.0])),
    ("three joints", lambda s: joint_state(s, [*names.WHEEL_JOINTS, "caster"], [1., 1., 1.])),
    ("no velocities", lambda s: joint_state(s, list(names.WHEEL_JOINTS), [])),
]
DRIVE_STEPS = 3


def _robot_1_plan(stamp: int, k: int) -> list[JointState]:
    """Drive, then one malformed command per kind, then a stale and a future-stamped fast
    command each followed by the real (zero) answer, then zero."""
    if k < DRIVE_STEPS:
        return [codec.encode_wheel_cmd(stamp, 3.0, 3.0)]
    k -= DRIVE_STEPS
    if k < len(BAD_COMMANDS):
        return [BAD_COMMANDS[k][1](stamp)]
    k -= len(BAD_COMMANDS)
    zero = codec.encode_wheel_cmd(stamp, 0.0, 0.0)
    if k == 0:
        return [codec.encode_wheel_cmd(stamp - DT, 5.0, 5.0), zero]
    if k == 1:
        return [codec.encode_wheel_cmd(stamp + 10**10, 5.0, 5.0), zero]
    return [zero]


def test_malformed_and_misstamped_wheel_commands_are_counted_and_stop_the_robot(
        procs, tmp_path, ros_env):
    world = write_world(tmp_path, {**FAR_WORLD, "trial": {"t_out_s": 4.0}})
    out = tmp_path / "run"
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(out)])
    fake = Responder({"robot_1": _robot_1_plan, "robot_2": driving(1.0, 1.0)},
                     int(ros_env["ROS_DOMAIN_ID"]))
    try:
        assert fake.spin_until(lambda: arena.poll() is not None, 60.0), arena.log_path.read_text()
        fake.spin_until(lambda: False, 0.2)
    finally:
        fake.close()
    assert arena.returncode == 0, arena.log_path.read_text()
    record = json.loads((out / "result.json").read_text())
    assert record["rejected_messages"] == {"wheel_cmd": len(BAD_COMMANDS), "wheel_cmd stamp": 2}
    assert record["sim_time_s"] == 4.0 and record["interrupted"] is False
    assert [r["responsive"] for r in record["robots"]] == [True, True]
    assert fake.status["rejected_messages"] == str(len(BAD_COMMANDS) + 2)
    assert fake.status["unresponsive"] == "0"
    # Every step answered once, by the bad command where there was one: no step was missed.
    assert fake.answered["robot_1"] == [k * DT for k in range(21)]
    poses = fake.poses["robot_1"]
    assert poses[DRIVE_STEPS * DT] != poses[(DRIVE_STEPS - 1) * DT]  # it was driving
    # From the first bad command on it stands still, to the last bit: bad commands count as
    # zero, mis-stamped ones are not applied.
    held = poses[DRIVE_STEPS * DT]
    assert [poses[k * DT] for k in range(DRIVE_STEPS, 21)] == [held] * (21 - DRIVE_STEPS)
    log = arena.log_path.read_text()
    assert log.count("rejected ") == 2  # the first of each kind, not every one
    assert "rejected robot_1 wheel_cmd: names ['left', 'right']" not in log
    assert "rejected robot_1 wheel_cmd: left_wheel velocity nan rad/s, expected finite" in log
    assert (f"rejected robot_1 wheel_cmd stamp {(DRIVE_STEPS + len(BAD_COMMANDS) - 1) * DT} ns, "
            f"expected {(DRIVE_STEPS + len(BAD_COMMANDS)) * DT} ns") in log


# --- parameters ----------------------------------------------------------------------------
def _call(part: _Participant, srv_type: type, name: str, request: object) -> object:
    client = part.node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=20.0), f"{name} not served"
    # The request topic can match before the reply topic does (a loaded machine): a reply
    # sent before the server has matched our reader is lost, so ask again.
    for _ in range(3):
        future = client.call_async(request)
        if part.spin_until(future.done, 10.0):
            return future.result()
        client.remove_pending_request(future)
    raise AssertionError(f"{name} not answered in 3 tries of 10 s")


NUMERIC = (ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE)
ROS_OWN = {"use_sim_time", "start_type_description_service"}  # declared by rclpy itself


def _describe(part: _Participant, node: str) -> dict[str, object]:
    listed = _call(part, ListParameters, f"{node}/list_parameters", ListParameters.Request())
    params = sorted(listed.result.names)
    types = _call(part, GetParameterTypes, f"{node}/get_parameter_types",
                  GetParameterTypes.Request(names=params)).types
    descs = _call(part, DescribeParameters, f"{node}/describe_parameters",
                  DescribeParameters.Request(names=params)).descriptors
    assert [d.name for d in descs] == params
    for name, kind, desc in zip(params, types, descs):
        assert kind != ParameterType.PARAMETER_NOT_SET and desc.type == kind, name
        if name not in ROS_OWN:
            assert desc.description and desc.read_only, name
    return {d.name: d for d in descs}


def _set(part: _Participant, node: str, name: str, value: ParameterValue) -> tuple[bool, str]:
    result = _call(part, SetParameters, f"{node}/set_parameters", SetParameters.Request(
        parameters=[Parameter(name=name, value=value)])).results[0]
    return result.successful, result.reason


def _value(kind: int, **field: object) -> ParameterValue:
    return ParameterValue(type=kind, **field)


def _live_nodes(procs, tmp_path):
    world = write_world(tmp_path, {**FAR_WORLD, "robots": {**FAR_WORLD["robots"], "count": 2}})
    procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                          "--out", str(tmp_path / "run")])
    procs.start("robot", [str(BIN / "colcos-robot"), "--ros-args", "-r", "__ns:=/robot_1"])


def test_every_parameter_is_typed_ranged_and_refused_at_run_time(procs, tmp_path, ros_env):
    _live_nodes(procs, tmp_path)  # the arena waits for robot_2 for its start-up timeout
    part = _Participant("param_probe", int(ros_env["ROS_DOMAIN_ID"]))
    try:
        for node, expected in (("/arena", {"robots": (1, 1000), "t_out_s": (0.0, 1e7),
                                           "control_rate_hz": (0.1, 1000.0)}),
                               ("/robot_1/robot", {"index": (0, 100000),
                                                   "hold_after_s": (0.0, 3600.0),
                                                   "base_speed_m_s": (0.0, 0.1)})):
            descs = _describe(part, node)
            unranged = sorted(n for n, d in descs.items() if d.type in NUMERIC
                              and not (d.integer_range or d.floating_point_range))
            assert unranged == [], node
            for name, (lo, hi) in expected.items():
                rng = (descs[name].integer_range or descs[name].floating_point_range)[0]
                assert (rng.from_value, rng.to_value) == (lo, hi), (node, name)
            kind = ParameterType.PARAMETER_INTEGER
            name = "robots" if node == "/arena" else "index"
            for value in (_value(ParameterType.PARAMETER_STRING, string_value="abc"),
                          _value(kind, integer_value=-5), _value(kind, integer_value=2)):
                ok, reason = _set(part, node, name, value)
                assert ok is False and name in reason, reason
            ok, reason = _set(part, node, "bogus", _value(kind, integer_value=1))
            assert ok is False and reason, reason
            got = _call(part, GetParameters, f"{node}/get_parameters",
                        GetParameters.Request(names=[name])).values[0]
            assert got.integer_value == (2 if node == "/arena" else 0)  # unchanged
    finally:
        part.close()


def test_seed_parameter_has_its_range(procs, tmp_path, ros_env):
    _live_nodes(procs, tmp_path)
    part = _Participant("param_probe", int(ros_env["ROS_DOMAIN_ID"]))
    try:
        for node in ("/arena", "/robot_1/robot"):
            seed = _describe(part, node)["seed"]
            assert [(r.from_value, r.to_value) for r in seed.integer_range] == [(0, 2**63 - 1)]
    finally:
        part.close()


def test_wrong_parameters_and_config_are_refused_at_start_naming_the_key(procs, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"arena": {"ros__parameters": {"robots": 2, "speed": 1}}}))
    worlds = {
        "type": write_world(tmp_path, {"trial": {"t_out_s": "long"}}, "type.yaml"),
        "range": write_world(tmp_path, {"trial": {"control_rate_hz": 0}}, "range.yaml"),
        "ctl_key": write_world(tmp_path, {"controller": {"speed": 1.0}}, "ctl_key.yaml"),
        "ctl_range": write_world(tmp_path, {"controller": {"base_speed_m_s": 5.0}},
                                 "ctl_range.yaml"),
    }
    arena = [str(BIN / "colcos-arena"), "--out", str(tmp_path / "out")]
    robot = str(BIN / "colcos-robot")
    ns = ["-r", "__ns:=/robot_1"]
    cases = {  # argv, text the message must hold
        "arena unknown -p": ([*arena, "--ros-args", "-p", "bogus:=1"], "'bogus'"),
        "arena params file": ([*arena, "--ros-args", "--params-file", str(params)], "'speed'"),
        "arena type -p": ([*arena, "--ros-args", "-p", "t_out_s:=abc"], "t_out_s"),
        "arena enum -p": ([*arena, "--ros-args", "-p", "timing:=fast"], "timing"),
        "arena range -p": ([*arena, "--ros-args", "-p", "sigma_a:=50.0"], "sigma_a"),
        "arena yaml type": ([*arena, "--config", str(worlds["type"])], "trial.t_out_s"),
        "arena yaml range": ([*arena, "--config", str(worlds["range"])],
                             "trial.control_rate_hz"),
        "robot unknown -p": ([robot, "--ros-args", *ns, "-p", "bogus:=1"], "'bogus'"),
        "robot type -p": ([robot, "--ros-args", *ns, "-p", "base_speed_m_s:=abc"],
                          "base_speed_m_s"),
        "robot range -p": ([robot, "--ros-args", *ns, "-p", "base_speed_m_s:=5.0"],
                           "base_speed_m_s"),
        "robot yaml key": ([robot, "--config", str(worlds["ctl_key"]), "--ros-args", *ns],
                           "controller.speed"),
        "robot yaml range": ([robot, "--config", str(worlds["ctl_range"]), "--ros-args", *ns],
                             "controller.base_speed_m_s"),
    }
    started = {case: procs.start(case.replace(" ", "_"), argv)
               for case, (argv, _) in cases.items()}
    for case, proc in started.items():
        rc = proc.wait(timeout=60)
        log = proc.log_path.read_text()
        assert rc == 2, (case, log)
        assert cases[case][1] in log, (case, log)
        assert "Traceback" not in log, (case, log)
    assert not (tmp_path / "out").exists()


def test_refused_release_calls_leave_the_pheromone_image_unchanged(procs, tmp_path, ros_env):
    """Moving, twice, unknown robot: refused with the reason, and the screen is untouched."""
    world = write_world(tmp_path, {
        "arena": {"pixels_x": 286, "pixels_y": 160},
        "robots": {"count": 2, "poses": [[0.2, 0.2, 0.0], [0.2, 0.6, 0.0]]},
        "goals": {"positions": [[1.0, 0.4], [1.2, 0.4]]}, "trial": {"t_out_s": 300.0}})
    arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                  "--out", str(tmp_path / "run")])
    robot = FakeRobot("robot_1", int(ros_env["ROS_DOMAIN_ID"]), others=("robot_2",))
    images: list[bytes] = []
    robot.node.create_subscription(Image, names.PHEROMONE_IMAGE,
                                   lambda m: images.append(bytes(m.data)),
                                   qos.PHEROMONE_IMAGE_QOS)
    stranger = robot.node.create_client(Trigger, names.robot_topic("robot_9",
                                                                   names.RELEASE_PHEROMONE))

    def steps(k: int) -> None:
        seen = len(robot.stamps)
        assert robot.spin_until(lambda: len(robot.stamps) >= seen + k, 20.0)

    try:
        robot.command = (2.0, 2.0)
        assert robot.spin_until(lambda: len(robot.stamps) >= 3 and images, 30.0), (
            arena.log_path.read_text())
        before = images[-1]
        moving = robot.release()
        assert (moving.success, moving.message) == (False, Refusal.MOVING.value)
        robot.command = (0.0, 0.0)
        steps(3)
        assert images == [before]  # no new image: the field did not change
        granted = robot.release()
        assert (granted.success, granted.message) == (True, "released")
        assert robot.spin_until(lambda: len(images) == 2, 20.0)
        after = images[-1]
        assert after != before  # the repellent is on the screen
        again = robot.release()
        assert (again.success, again.message) == (False, Refusal.ALREADY_RELEASED.value)
        steps(3)
        assert images == [before, after]
        # A robot the world does not have: no such service (the arena serves robot_1..N).
        assert not stranger.wait_for_service(timeout_sec=2.0)
    finally:
        robot.close()
