"""The formats of ``/arena/status``'s lists and their parsers: the arena writes them, a
live view reads them back (the keys are in :mod:`colcos_interfaces_py.names`).

A robot list is robot names joined by ``", "`` (``robot_3, robot_4``; empty: none). Goal
assignments are ``robot:goal`` entries joined likewise (``robot_2:0, robot_1:1``: robot_2
holds goal 0, numbered as result.json numbers goals). A parser takes every well-formed entry
and gives back the others as written, refused.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

from colcos_interfaces_py import names

T = TypeVar("T")
SEPARATOR = ", "
_ASSIGNMENT = re.compile(r"^(.+):([0-9]+)$")


@dataclass(frozen=True)
class Parsed(Generic[T]):
    """A list read back: its well-formed entries in order, and the others as written."""

    values: tuple[T, ...]
    refused: tuple[str, ...] = ()


def _entries(text: str) -> list[str]:
    return [entry.strip() for entry in text.split(",") if entry.strip()]


def _robot(name: str) -> str:
    if not names.is_robot(name):
        raise ValueError(f"robot name {name!r} is not of the form robot_<n> with n >= 1")
    return name


def format_robots(robots: Iterable[str]) -> str:
    """A robot list of ``robots`` (robot names, in the order given).

    Raises:
        ValueError: one is no robot's name (it is named).
    """
    return SEPARATOR.join(_robot(name) for name in robots)


def parse_robots(text: str) -> Parsed[str]:
    """The robot names of a robot list; an entry that is no robot's name is refused."""
    robots: list[str] = []
    refused: list[str] = []
    for entry in _entries(text):
        (robots if names.is_robot(entry) else refused).append(entry)
    return Parsed(tuple(robots), tuple(refused))


def format_goal_assignments(assigned: Iterable[tuple[str, int]]) -> str:
    """The goal assignments of ``assigned``: (robot name, goal index >= 0) pairs, in order.

    Raises:
        ValueError: a robot name or goal index that is not one (it is named).
    """
    out = []
    for robot, goal in assigned:
        if isinstance(goal, bool) or not isinstance(goal, int) or goal < 0:
            raise ValueError(f"goal {goal!r} of {robot!r} must be an index >= 0")
        out.append(f"{_robot(robot)}:{goal}")
    return SEPARATOR.join(out)


def parse_goal_assignments(text: str) -> Parsed[tuple[str, int]]:
    """The (robot name, goal index) pairs of goal assignments; an entry that is not
    ``robot_<n>:<goal>`` is refused."""
    taken: list[tuple[str, int]] = []
    refused: list[str] = []
    for entry in _entries(text):
        match = _ASSIGNMENT.match(entry)
        if match is not None and names.is_robot(match.group(1)):
            taken.append((match.group(1), int(match.group(2))))
        else:
            refused.append(entry)
    return Parsed(tuple(taken), tuple(refused))
