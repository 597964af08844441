"""The contract suite: one unchanged ``colcos-robot`` fed by each swappable sensor source.

Each source of readings (the simulated arena, a bag replay, the serial bridge with a fake
robot on a pseudo-terminal) is started once (a module-scoped, parametrized fixture); a
test-side observer collects every ``/robot_1/wheel_cmd`` and, where the source serves no
release service, stands in for it (always granting). Then the same assertions run on what
each source gave:

| assertion | arena | bag | serial |
|---|---|---|---|
| every reading answered by exactly one wheel_cmd with its stamp | all | all | from the first answered on |
| commands finite, two named wheels, within spec.max_wheel_speed_rad_s | yes | yes | yes |
| zero readings (before any other) drive forward at v_b = 4 cm/s | yes | yes | yes |
| commands a pure function of readings and seed | yes | yes | yes |
| one release, requested before the reading's command is sent | served in that step | stand-in | stand-in |
| a silent source gets one zero hold command stamped last + 1 ns | yes | yes | yes |

Why the columns differ:
- Which readings the robot received. The arena (``--wait-for-listener`` the observer) and
  the observer see every reading; a lockstep arena re-sends first readings until answered,
  so a stamp may be offered twice and must still be answered once. The bag's readings are
  its messages (read back from the bag; it holds the first reading twice, as recordings of
  lockstep runs can, and one malformed reading); the player waits for the robot's
  subscriptions, so none is lost. The bridge publishes telemetry the moment it arrives, as
  on the rig, so readings written before its publishers matched the robot's subscriptions
  are lost: the fixture sends zero frames one at a time until one is answered, and the
  contract covers every reading from the first answered one on.
- Purity. The expected commands come from ``controller.step`` applied to the readings the
  robot received, in stamp order, with ``robot_rng(seed, 1)`` drawing four uniforms per
  well-formed reading and none for a malformed one, and a granted release (the stand-ins
  grant, the arena grants a robot stopped on a goal): docs/interfaces.md, "Random streams".
  The bag's readings are written here, so this also stands for "equal to the recorded
  commands"; the bridge's stamps come from its clock, so its readings are taken as observed.
- Release. The arena's result.json gives the step in which it granted the release; a
  stand-in records which commands had arrived when it was called (the robot sends the
  command of the release reading only after the answer).
"""

from __future__ import annotations

import math
import os
import re
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from support import BIN, DOMAINS, Processes, clean_stale_shm, loopback_only, shm_files
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from rosprobe import _Participant
from sensor_msgs.msg import Image, JointState, LaserScan
from std_srvs.srv import Trigger
from test_rig_frames import wire_telemetry
from test_rig_serial import ZERO, FakeRadio

from colcos_bag import reader
from colcos_interfaces_py.qos import Qos
from colcos_bag.writer import BagWriter
from colcos_interfaces_py import codec, names
from colcos_runtime import qos
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.seeding import robot_rng
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_robot import controller
from colcos_interfaces_py.controller_params import ControllerParams
from colcos_robot.controller import Memory

ROBOT = "robot_1"
OBSERVER = "contract_observer"
DT = 0.2  # the robot's control period (default 5 Hz; the arena's world keeps it)
HOLD_AFTER_S = 2.0  # RobotRuntime.hold_after_s default
STEP = 200_000_000
JAZZY = get_typestore(Stores.ROS2_JAZZY)
SEEDS = {"arena": 2, "bag": 5, "serial": 7}
# One robot 25 cm from its goal, heading 0.3 rad off it: zero readings first, then the
# goal's pheromone, a stop on the goal and a release; the trial ends when the release is
# granted (34 steps). A 5 mm screen pixel: with the 1920 x 1080 image (6 MB, UDP only) a
# listener (this observer, or the robot itself) often stops receiving the arena's readings,
# /clock and poses after 3 or 4 steps (docs/bag.md, known problem 2); the contract does
# not depend on the screen's resolution.
ARENA_WORLD = {"arena": {"pixels_x": 286, "pixels_y": 160},
               "robots": {"count": 1, "poses": [[0.55, 0.40, 0.3]]},
               "goals": {"positions": [[0.80, 0.40]]},
               "trial": {"seed": SEEDS["arena"], "t_out_s": 20.0}}


# --- what a source gave ------------------------------------------------------------------
@dataclass(frozen=True)
class ReleaseCall:
    """One release_pheromone call: granted?, the arena's step, commands seen at the call."""

    granted: bool
    step_ns: int | None  # arena: the step (reading stamp) during which it was served
    answered_before: frozenset[int] | None  # stand-in: command stamps received before it


@dataclass(frozen=True)
class Run:
    """What one source offered the robot and what the robot answered."""

    source: str
    seed: int
    readings: dict[int, tuple[Image, LaserScan]]  # every reading offered, by stamp
    copies: Counter[int]  # how often each stamp was offered
    must_answer: list[int]  # stamps the robot received (see the module docstring)
    commands: list[JointState]  # every wheel_cmd, in arrival order
    release_calls: list[ReleaseCall]

    def received(self) -> list[tuple[int, Image, LaserScan]]:
        return [(s, *self.readings[s]) for s in self.must_answer]

    def answers(self) -> list[JointState]:
        return [c for c in self.commands if stamp(c) in self.readings]


def stamp(msg: Any) -> int:
    return codec.stamp_ns(msg.header.stamp)


def wheels(msg: JointState) -> tuple[float, float]:
    speeds = dict(zip(msg.name, msg.velocity))
    return speeds[names.LEFT_WHEEL], speeds[names.RIGHT_WHEEL]


def is_zero_reading(colour: Image, proximity: LaserScan) -> bool:
    """No pheromone under any sensor and no obstacle in any beam."""
    return not codec.decode_colour_sensors(colour).any() and bool(
        np.isinf(codec.decode_proximity(proximity)[1]).all())


def expected_commands(readings: list[tuple[int, Image, LaserScan]], seed: int,
                      params: ControllerParams = ControllerParams(), dt: float = DT
                      ) -> tuple[list[tuple[int, float, float]], list[int]]:
    """The commands and release stamps that readings give a fresh robot_1 of ``seed``.

    As docs/interfaces.md specifies the robot: four uniforms from ``robot_rng(seed, 1)`` per
    well-formed reading, none for a malformed one (answered with zero); a granted release
    is answered with zero and keeps the controller's new state.
    """
    rng = robot_rng(seed, names.robot_index(ROBOT))
    state = Memory.initial(())
    commands: list[tuple[int, float, float]] = []
    releases: list[int] = []
    for t, colour, proximity in readings:
        try:
            raw = codec.decode_colour_sensors(colour)
            angles, ranges = codec.decode_proximity(proximity)
        except MessageFormatError:
            commands.append((t, 0.0, 0.0))
            continue
        u = rng.random(controller.UNIFORMS_PER_STEP)
        state, speeds, release = controller.step(
            state, controller.perceive(raw, DEFAULT_SPEC), angles, ranges, u, dt, params,
            DEFAULT_SPEC)
        if bool(release):
            releases.append(t)
            commands.append((t, 0.0, 0.0))
        else:
            commands.append((t, float(speeds[0]), float(speeds[1])))
    return commands, releases


# --- the observer ------------------------------------------------------------------------
class Observer(_Participant):
    """Takes robot_1's wheel commands; optionally its readings, the arena's other topics
    (so that ``--wait-for-listener`` waits for it) and a stand-in release service."""

    def __init__(self, domain: int, *, readings: bool, arena: bool, release: bool) -> None:
        super().__init__(OBSERVER, domain)
        self.commands: list[JointState] = []
        self.colour: dict[int, list[Image]] = {}
        self.prox: dict[int, list[LaserScan]] = {}
        self.release_calls: list[ReleaseCall] = []
        topic = lambda relative: names.robot_topic(ROBOT, relative)  # noqa: E731
        self.subs = [self.node.create_subscription(
            JointState, topic(names.WHEEL_CMD), self.commands.append, qos.COMMAND_QOS)]
        if readings:
            self.subs += [
                self.node.create_subscription(
                    Image, topic(names.COLOUR_SENSORS),
                    lambda m: self.colour.setdefault(stamp(m), []).append(m), qos.SENSOR_QOS),
                self.node.create_subscription(
                    LaserScan, topic(names.PROXIMITY),
                    lambda m: self.prox.setdefault(stamp(m), []).append(m), qos.SENSOR_QOS)]
        if arena:
            for kind, name, profile in (
                    (Clock, names.CLOCK, qos.CLOCK_QOS),
                    (Image, names.PHEROMONE_IMAGE, qos.PHEROMONE_IMAGE_QOS),
                    (DiagnosticArray, names.ARENA_STATUS, qos.STATUS_QOS),
                    (PoseStamped, topic(names.TRACKED_POSE), qos.POSE_QOS)):
                self.subs.append(self.node.create_subscription(
                    kind, name, lambda m: None, profile, raw=True))
        if release:
            self.srv = self.node.create_service(Trigger, topic(names.RELEASE_PHEROMONE),
                                                self._on_release)

    def _on_release(self, request: Any, response: Trigger.Response) -> Trigger.Response:
        self.release_calls.append(ReleaseCall(
            True, None, frozenset(stamp(c) for c in self.commands)))
        response.success, response.message = True, "released"
        return response

    def offered(self) -> dict[int, tuple[Image, LaserScan]]:
        return {s: (self.colour[s][0], self.prox[s][0])
                for s in sorted(self.colour.keys() & self.prox.keys())}

    def copies(self) -> Counter[int]:
        return Counter({s: max(len(self.colour[s]), len(self.prox[s])) for s in self.offered()})

    def subscribers(self, count: int) -> bool:
        return all(self.node.count_subscribers(names.robot_topic(ROBOT, t)) == count
                   for t in (names.COLOUR_SENSORS, names.PROXIMITY))

    def wait_for_commander(self) -> None:
        """Until our wheel_cmd subscription has matched the robot's publisher (and a moment
        for the robot's side): the robot waits only for its source to listen."""
        if not self.spin_until(lambda: self.subs[0].get_publisher_count() >= 1, 30.0):
            raise AssertionError("no wheel_cmd publisher matched the observer")
        self.spin_until(lambda: False, 0.3)

    def all_answered_from_first(self) -> bool:
        """Every reading from the first answered one on has a command."""
        offered = self.offered()
        answered = {stamp(c) for c in self.commands} & set(offered)
        return bool(answered) and answered >= {s for s in offered if s >= min(answered)}

    def wait_for_hold(self, offered: set[int]) -> None:
        """Spin until the robot's hold command (a stamp that answers no reading) has come,
        then a moment more, so that a second one would be seen too."""
        self.spin_until(lambda: any(stamp(c) not in offered for c in self.commands),
                        HOLD_AFTER_S + 3.0)
        self.spin_until(lambda: False, 0.5)


def robot_argv(seed: int, *extra: str) -> list[str]:
    return [str(BIN / "colcos-robot"), *extra, "--ros-args", "-r", f"__ns:=/{ROBOT}",
            "-p", f"seed:={seed}"]


def must_answer_from_first_answer(offered: dict[int, Any], commands: list[JointState]
                                  ) -> list[int]:
    answered = [stamp(c) for c in commands if stamp(c) in offered]
    if not answered:
        raise AssertionError("the robot answered none of the readings")
    return [s for s in offered if s >= min(answered)]


# --- the sources -------------------------------------------------------------------------
def run_arena(procs: Processes, domain: int, tmp: Path) -> Run:
    """colcos-arena (lockstep, one robot facing its goal) and the robot."""
    world = tmp / "world.yaml"
    world.write_text(yaml.safe_dump(ARENA_WORLD))
    out = tmp / "run"
    obs = Observer(domain, readings=True, arena=True, release=False)
    try:
        robot = procs.start("robot", robot_argv(SEEDS["arena"], "--config", str(world)))
        obs.wait_for_commander()
        arena = procs.start("arena", [str(BIN / "colcos-arena"), "--config", str(world),
                                      "--out", str(out), "--wait-for-listener", OBSERVER])
        if not obs.spin_until(lambda: arena.poll() is not None, 40.0):
            raise AssertionError(
                f"the arena did not finish in 40 s:\n{arena.log_path.read_text()}\nrobot:\n"
                f"{robot.log_path.read_text()}\nobserver hears "
                f"{obs.node.count_publishers(names.CLOCK)} /clock publisher(s)")
        assert arena.returncode == 0, arena.log_path.read_text()
        record = yaml.safe_load((out / "result.json").read_text())
        steps = round(record["sim_time_s"] / DT) + 1
        obs.spin_until(lambda: len(obs.offered()) >= steps, 5.0)
        offered = obs.offered()
        obs.wait_for_hold(set(offered))
        commands, copies = list(obs.commands), obs.copies()
    finally:
        obs.close()
    # The observer heard the whole trial: one reading per step, t_0 = 0 on.
    assert list(offered) == [k * STEP for k in range(steps)], (list(offered), steps)
    robot = record["robots"][0]
    calls = re.findall(rf"{ROBOT} release at t = [0-9.]+ s: (.*)$",
                       arena.log_path.read_text(), re.MULTILINE)
    release_calls = [ReleaseCall(why == "released",
                                 round(robot["release_time_s"] * 1e9) if why == "released"
                                 else None, None) for why in calls]
    assert record["success"] and robot["released"], record
    return Run("arena", SEEDS["arena"], offered, copies, list(offered), commands,
               release_calls)


def reading_cdr(colour: Image, proximity: LaserScan) -> tuple[bytes, bytes]:
    """CDR of a reading pair (rosbags' serializer: rclpy's pads, docs/bag.md problem 4)."""
    types = JAZZY.types

    def header(msg: Any) -> Any:
        return types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=msg.header.stamp.sec,
                                                       nanosec=msg.header.stamp.nanosec),
            frame_id=msg.header.frame_id)

    image = types["sensor_msgs/msg/Image"](
        header=header(colour), height=colour.height, width=colour.width,
        encoding=colour.encoding, is_bigendian=colour.is_bigendian, step=colour.step,
        data=np.frombuffer(bytes(colour.data), dtype=np.uint8))
    scan = types["sensor_msgs/msg/LaserScan"](
        header=header(proximity), angle_min=proximity.angle_min,
        angle_max=proximity.angle_max, angle_increment=proximity.angle_increment,
        time_increment=0.0, scan_time=0.0, range_min=proximity.range_min,
        range_max=proximity.range_max,
        ranges=np.asarray(proximity.ranges, dtype=np.float32),
        intensities=np.array([], dtype=np.float32))
    return (bytes(JAZZY.serialize_cdr(image, "sensor_msgs/msg/Image")),
            bytes(JAZZY.serialize_cdr(scan, "sensor_msgs/msg/LaserScan")))


def reading(t: int, blue: tuple[float, float, float, float] = (0, 0, 0, 0),
            ranges: tuple[float, float, float] = (math.inf,) * 3) -> tuple[Image, LaserScan]:
    """A reading at stamp t: blue screen levels under sensors Y+, X+, Y-, X-; beam ranges."""
    counts = np.zeros((4, 4), dtype=np.uint16)
    counts[:, 2] = np.rint(np.array(blue) * DEFAULT_SPEC.counts_per_level)
    counts[:, 3] = counts[:, 2]
    return (codec.encode_colour_sensors(counts, t, ROBOT),
            codec.encode_proximity(np.array(ranges), t, ROBOT, DEFAULT_SPEC))


GRADIENT = (70.0, 60.0, 50.0, 60.0)  # mean 60 >= guide threshold 40, uphill to the left
GOAL = (250.0,) * 4  # mean above the stop threshold 235


def bag_readings() -> list[tuple[Image, LaserScan]]:
    """Zero x3 (the first twice), an obstacle 2 cm off the left beam, zero x4, a malformed
    reading (rgb8), the goal's gradient x3, the goal x4 (stop, release, stopped x2)."""
    plan: list[dict[str, Any]] = [{}, {}, {}, {"ranges": (math.inf, math.inf, 0.02)},
                                  {}, {}, {}, {}, {"bad": True}, *[{"blue": GRADIENT}] * 3,
                                  *[{"blue": GOAL}] * 4]
    out = []
    for k, step in enumerate(plan, start=1):
        colour, proximity = reading(k * STEP, step.get("blue", (0, 0, 0, 0)),
                                    step.get("ranges", (math.inf,) * 3))
        if step.get("bad"):
            colour.encoding = "rgb8"
        out.append((colour, proximity))
    return [out[0], *out]  # the first reading twice


def write_bag(path: Path) -> None:
    writer = BagWriter(path)
    colour_topic = names.robot_topic(ROBOT, names.COLOUR_SENSORS)
    prox_topic = names.robot_topic(ROBOT, names.PROXIMITY)
    writer.add_topic(colour_topic, "sensor_msgs/msg/Image", [Qos()])
    writer.add_topic(prox_topic, "sensor_msgs/msg/LaserScan", [Qos()])
    for k, (colour, proximity) in enumerate(bag_readings()):
        colour_cdr, prox_cdr = reading_cdr(colour, proximity)
        log_time = 1_000_000_000 + k * 40_000_000  # 25 readings/s
        writer.write(colour_topic, log_time, colour_cdr)
        writer.write(prox_topic, log_time + 1, prox_cdr)
    writer.close()


def run_bag(procs: Processes, domain: int, tmp: Path) -> Run:
    """colcos-bag play of a bag of hand-built readings, a stand-in release service."""
    bag = tmp / "bag"
    write_bag(bag)
    offered: dict[int, tuple[Image, LaserScan]] = {}
    copies: Counter[int] = Counter()
    pending: dict[int, Image] = {}
    for raw in reader.read_raw(bag):  # the readings are what the bag holds
        kind = Image if raw.type == "sensor_msgs/msg/Image" else LaserScan
        msg = deserialize_message(raw.data, kind)
        if kind is Image:
            pending[stamp(msg)] = msg
        else:
            copies[stamp(msg)] += 1
            offered.setdefault(stamp(msg), (pending[stamp(msg)], msg))
    obs = Observer(domain, readings=False, arena=False, release=True)
    try:
        procs.start("robot", robot_argv(SEEDS["bag"]))
        if not obs.spin_until(lambda: obs.subscribers(1), 30.0):
            raise AssertionError("the robot never subscribed to its sensors")
        player = procs.start("play", [str(BIN / "colcos-bag"), "play", str(bag),
                                      "--wait-for-subscribers", "30"])
        if not obs.spin_until(lambda: player.poll() is not None, 40.0):
            raise AssertionError("the player did not finish:\n" + player.log_path.read_text())
        assert player.returncode == 0, player.log_path.read_text()
        obs.wait_for_hold(set(offered))
        commands, calls = list(obs.commands), list(obs.release_calls)
    finally:
        obs.close()
    return Run("bag", SEEDS["bag"], offered, copies, sorted(offered), commands, calls)


def frame(colour: tuple[float, float, float, float] = (0, 0, 0, 0),
          ir_on: tuple[int, int, int] = (0, 0, 0)) -> bytes:
    """Telemetry of radio ID 3: blue levels under left, front, right, back; IR counts."""
    blue = [int(round(level * DEFAULT_SPEC.counts_per_level)) for level in colour]
    sides = dict(ZERO, **{side: (0, 0, b) for side, b in
                          zip(("left", "front", "right", "back"), blue)})
    return wire_telemetry(3, sides, ir_on=ir_on)


# Zero x3, the left IR sensor 2 cm from an obstacle, zero x3, the gradient x3, the goal x4.
SERIAL_SCRIPT = [frame(), frame(), frame(), frame(ir_on=(1000, 0, 0)), frame(), frame(),
                 frame(), *[frame(GRADIENT)] * 3, *[frame(GOAL)] * 4]


def run_serial(procs: Processes, domain: int, tmp: Path) -> Run:
    """colcos-serial-bridge on a pty whose fake robot answers polls from a script."""
    script: list[bytes] = []

    def answer(robot_id: int) -> bytes | None:
        return script.pop(0) if robot_id == 3 and script else None

    radio = FakeRadio(answer)
    obs = Observer(domain, readings=True, arena=False, release=True)
    try:
        bridge = procs.start("bridge", [str(BIN / "colcos-serial-bridge"), "--port",
                                        radio.path, "--robot", f"{ROBOT}=3",
                                        "--poll-rate-hz", "20", "--no-follow-trial"])
        robot = procs.start("robot", robot_argv(SEEDS["serial"]))
        obs.wait_for_commander()
        if not obs.spin_until(lambda: obs.subscribers(2), 30.0):
            raise AssertionError("the robot never subscribed to its sensors")
        # Zero frames one at a time until one reaches both the robot (it answers) and us:
        # the bridge's publishers may match our subscriptions later than the robot's, and a
        # volatile reading sent before is lost to us.
        deadline = time.monotonic() + 15.0
        warmed = lambda: bool(obs.commands) and bool(obs.offered())  # noqa: E731
        while not warmed() and time.monotonic() < deadline:
            if not script:
                script.append(frame())
            obs.spin_until(warmed, 0.3)
        if not warmed():
            raise AssertionError(
                f"the robot never answered a reading through the bridge that we saw too "
                f"({len(obs.offered())} readings seen, {len(obs.commands)} commands, "
                f"{len(radio.requests)} polls)\nbridge:\n"
                f"{bridge.log_path.read_text()}\nrobot:\n{robot.log_path.read_text()}")
        obs.spin_until(lambda: False, 0.3)
        warm = len(obs.offered())
        script.extend(SERIAL_SCRIPT)
        if not obs.spin_until(lambda: len(obs.offered()) == warm + len(SERIAL_SCRIPT)
                              and obs.all_answered_from_first(), 15.0):
            raise AssertionError(
                f"{len(obs.offered()) - warm} of {len(SERIAL_SCRIPT)} scripted readings "
                f"published and answered ({len(script)} frames left unsent, "
                f"{len(radio.requests)} polls, fake radio alive: {radio.thread.is_alive()}, "
                f"bridge exit code {bridge.poll()})\nbridge:\n{bridge.log_path.read_text()}"
                f"\nrobot:\n{robot.log_path.read_text()}")
        offered = obs.offered()
        obs.wait_for_hold(set(offered))
        commands, calls, copies = list(obs.commands), list(obs.release_calls), obs.copies()
    finally:
        obs.close()
        radio.close()
    must = must_answer_from_first_answer(offered, commands)
    assert len(must) > len(SERIAL_SCRIPT), (len(must), len(offered))
    return Run("serial", SEEDS["serial"], offered, copies, must, commands, calls)


SOURCES = {"arena": run_arena, "bag": run_bag, "serial": run_serial}


@pytest.fixture(scope="module", params=list(SOURCES))
def run(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Run:
    """The robot fed by one source, run to the end; its processes are stopped before the
    assertions (everything they did is in the returned Run)."""
    if not loopback_only():
        pytest.fail("ROS tests must run in a loopback-only network namespace: use ./test.sh")
    env = dict(os.environ)
    env.update({"ROS_DOMAIN_ID": str(next(DOMAINS)),
                "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "PYTHONUNBUFFERED": "1",
                "PATH": f"{BIN}:{env.get('PATH', '')}"})
    tmp = tmp_path_factory.mktemp(request.param)
    logs = tmp / "proc-logs"
    logs.mkdir()
    before = shm_files()
    procs = Processes(env, logs)
    try:
        return SOURCES[request.param](procs, int(env["ROS_DOMAIN_ID"]), tmp)
    finally:
        procs.stop_all()
        clean_stale_shm(shm_files() - before)


# --- the contract ------------------------------------------------------------------------
def test_every_reading_is_answered_once_with_its_stamp(run: Run):
    answered = Counter(stamp(c) for c in run.answers())
    assert sorted(answered.elements()) == run.must_answer
    assert set(answered) <= set(run.readings)


def test_commands_are_finite_and_within_the_wheel_limit(run: Run):
    limit = DEFAULT_SPEC.max_wheel_speed_rad_s
    for msg in run.commands:
        # Raises unless the names are the two wheels' and both speeds finite.
        stamp_ns, left, right = codec.decode_wheel_cmd(msg)
        assert stamp_ns == stamp(msg) and abs(left) <= limit and abs(right) <= limit


def test_zero_readings_drive_forward_at_base_speed(run: Run):
    by_stamp = {stamp(c): wheels(c) for c in run.answers()}
    leading = []
    for t, colour, proximity in run.received():
        if not is_zero_reading(colour, proximity):
            break
        leading.append(t)
    assert len(leading) >= 2, leading
    for t in leading:
        left, right = by_stamp[t]
        rim = DEFAULT_SPEC.wheel_radius_m * (left + right) / 2
        assert abs(rim - 0.04) < 1e-12, (t, left, right)


def test_commands_are_a_pure_function_of_readings_and_seed(run: Run):
    expected, _ = expected_commands(run.received(), run.seed)
    got = sorted((stamp(c), *wheels(c)) for c in run.answers())
    assert got == expected
    # The scenario exercised more than driving straight: turns, a stop.
    assert len({(left, right) for _, left, right in expected}) >= 4


def test_release_requested_once_before_the_stop_is_answered(run: Run):
    _, releases = expected_commands(run.received(), run.seed)
    assert len(releases) == 1
    assert [c.granted for c in run.release_calls] == [True]
    call, t = run.release_calls[0], releases[0]
    if call.step_ns is not None:
        assert call.step_ns == t
    if call.answered_before is not None:
        assert t not in call.answered_before
    assert call.step_ns is not None or call.answered_before is not None
    assert wheels(next(c for c in run.answers() if stamp(c) == t)) == (0.0, 0.0)


def test_a_silent_source_gets_one_zero_hold_command(run: Run):
    extra = [(stamp(c), *wheels(c)) for c in run.commands if stamp(c) not in run.readings]
    assert extra == [(run.must_answer[-1] + 1, 0.0, 0.0)]
