"""The release service's answers: why a release is refused, and when a robot takes it as made.

A robot that stops on a goal calls ``/robot_i/release_pheromone`` (std_srvs/Trigger). The
arena answers ``success`` with :data:`RELEASED`, or a refusal whose message is one of
:class:`Refusal`'s values. Both sides of the service (the arena and the robot node, and the
batch engine standing in for both) decide with these definitions.
"""

from __future__ import annotations

import enum

RELEASED = "released"


class Refusal(enum.Enum):
    """Why the arena refuses a release; the value is the Trigger response's message.

    Listed in precedence order: where several apply, the first one is the answer.
    ``POSE_LOST`` (rig mode) applies only to a robot that has not released yet.
    """

    UNKNOWN = "unknown robot"
    DISABLED = "repellent disabled in this world"
    FINISHED = "trial already finished"
    POSE_LOST = "pose lost: no tracked pose within trial.pose_timeout_s"
    UNRESPONSIVE = "marked unresponsive"
    ALREADY_RELEASED = "already released"
    MOVING = "moving: the last applied command was not zero"


def taken(success: bool, message: str) -> bool:
    """Whether a robot takes its release as made: granted now, or made already (a retry
    whose first answer was lost). Any other refusal leaves the robot to ask again."""
    return success or message == Refusal.ALREADY_RELEASED.value
