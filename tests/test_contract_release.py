"""The release service's answers: written once by the arena, read once by the robot."""

from __future__ import annotations

import pytest

from colcos_interfaces_py import release
from colcos_interfaces_py.errors import MessageFormatError
from colcos_interfaces_py.release import RELEASED, Refusal


@pytest.mark.parametrize("answer", [None, *Refusal])
def test_every_answer_reads_back_as_written(answer: Refusal | None) -> None:
    assert release.answer(answer is None, release.message(answer)) is answer


def test_the_response_messages() -> None:
    assert release.message(None) == RELEASED == "released"
    assert release.message(Refusal.ALREADY_RELEASED) == "already released"


def test_a_release_is_taken_when_granted_or_made_already() -> None:
    assert [release.taken(a) for a in (None, *Refusal)] == [
        True, False, False, False, False, False, True, False]


@pytest.mark.parametrize(("success", "message"), [
    (True, "already released"), (False, "released"), (False, "no such refusal"),
    (True, ""),
])
def test_an_unknown_answer_is_refused_naming_it_and_the_known_ones(success: bool,
                                                                   message: str) -> None:
    with pytest.raises(MessageFormatError) as caught:
        release.answer(success, message)
    assert caught.value.kind == "release answer"
    assert str(caught.value) == (
        f"release answer: success {success} with message {message!r}; expected success with "
        "'released', or no success with one of 'unknown robot', 'repellent disabled in this "
        "world', 'trial already finished', 'pose lost: no tracked pose within "
        "trial.pose_timeout_s', 'marked unresponsive', 'already released', 'moving: the "
        "last applied command was not zero'")
