"""Errors of the robot package."""

from __future__ import annotations

from colcos_interfaces_py.errors import InterfaceError


class RobotError(InterfaceError):
    """Base class of errors raised by the robot package."""
