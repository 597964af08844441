"""What the arena sends: one step's messages (/clock, the pheromone image when it changed,
every robot's readings and pose) and the ``/arena/status`` DiagnosticArray."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock

from colcos_arena.node.endpoints import Endpoints
from colcos_arena.node.single import SingleTrial
from colcos_interfaces_py import codec
from colcos_interfaces_py.spec import RobotSpec


class StepPublisher:
    """Publishes each step's messages on ``endpoints`` and keeps the step's readings for a
    resend.

    ``clock``: publish /clock (lockstep: sim time is the step's stamp); ``readings``: publish
    every robot's readings and pose (not in rig mode: the real robots sense for themselves and
    the tracker sends the poses).
    """

    def __init__(self, endpoints: Endpoints, spec: RobotSpec, *, clock: bool,
                 readings: bool) -> None:
        self.endpoints = endpoints
        self.spec = spec
        self.clock = clock
        self.readings = readings
        self.image_version = -1
        # This step's (colour, proximity) per robot.
        self.sent: list[Any] = [None] * len(endpoints.robots)

    def step(self, trial: SingleTrial, stamp: int) -> None:
        """/clock, the image if it changed, then every robot's readings and pose at ``stamp``
        (ns)."""
        out = self.endpoints
        if self.clock:
            out.send(out.clock_pub, Clock(clock=codec.time_msg(stamp)))
        if self.image_version != trial.sim.field_version:
            self.image_version = trial.sim.field_version
            out.send(out.image_pub, codec.encode_rgb_image(trial.image(), stamp))
        if not self.readings:
            return
        # Unresponsive robots get readings too (not waited for): a restarted process that
        # answers one rejoins (Loop.command).
        raw, ranges = trial.readings()
        poses = trial.poses
        for i, robot in enumerate(out.robots):
            if out.pose_pubs[i].get_subscription_count():  # volatile: no one gets it
                x, y, heading = poses[i]
                out.send(out.pose_pubs[i], codec.encode_pose(x, y, heading, stamp))
            self.sent[i] = (codec.encode_colour_sensors(raw[i], stamp, robot),
                            codec.encode_proximity(ranges[i], stamp, robot, self.spec))
            out.send(out.colour_pubs[i], self.sent[i][0])
            out.send(out.prox_pubs[i], self.sent[i][1])

    def resend(self, i: int) -> None:
        """Robot i's readings of this step, again."""
        colour, proximity = self.sent[i]
        self.endpoints.send(self.endpoints.colour_pubs[i], colour)
        self.endpoints.send(self.endpoints.prox_pubs[i], proximity)


def status_array(values: dict[str, str], *, warn: bool, hardware_id: str,
                 stamp: int) -> DiagnosticArray:
    """``/arena/status``: one DiagnosticStatus of the status ``values`` (its message the
    ``state``), WARN if ``warn``, stamped ``stamp`` (ns)."""
    level = DiagnosticStatus.WARN if warn else DiagnosticStatus.OK
    array_msg = DiagnosticArray(status=[DiagnosticStatus(
        level=level, name="colcos arena", message=values["state"], hardware_id=hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in values.items()])])
    array_msg.header.stamp = codec.time_msg(stamp)
    return array_msg
