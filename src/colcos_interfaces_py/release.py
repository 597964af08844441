"""The release service's answers: why a release is refused, and when a robot takes it as made.

A robot that stops on a goal calls ``/robot_i/release_pheromone`` (std_srvs/Trigger). The
arena answers ``success`` with :data:`RELEASED`, or a refusal whose message is one of
:class:`Refusal`'s values. An answer is ``Refusal | None`` (None: released) on both sides of
the service (the arena and the robot node, and the batch engine standing in for both); the
Trigger response is written once (:func:`message`) and read once (:func:`answer`).
"""

from __future__ import annotations

import enum

from colcos_interfaces_py.errors import MessageFormatError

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


def taken(refusal: Refusal | None) -> bool:
    """Whether a robot takes its release as made: granted now (None), or made already (a
    retry whose first answer was lost). Any other refusal leaves the robot to ask again."""
    return refusal is None or refusal is Refusal.ALREADY_RELEASED


def message(refusal: Refusal | None) -> str:
    """The Trigger response's message of an answer (``success`` is ``refusal is None``)."""
    return RELEASED if refusal is None else refusal.value


def answer(success: bool, message: str) -> Refusal | None:
    """The answer a Trigger response ``(success, message)`` carries.

    Raises:
        MessageFormatError: not :data:`RELEASED` with success, nor a refusal's message
            without it.
    """
    if success and message == RELEASED:
        return None
    if not success:
        for refusal in Refusal:
            if refusal.value == message:
                return refusal
    known = ", ".join(repr(r.value) for r in Refusal)
    raise MessageFormatError("release answer", (
        f"success {success} with message {message!r}; expected success with {RELEASED!r}, "
        f"or no success with one of {known}"))
