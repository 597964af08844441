"""Errors of the rig-driver package."""

from __future__ import annotations

from colcos_interfaces_py.errors import ConfigError, InterfaceError


class RigError(InterfaceError):
    """Base class of errors raised by the rig-driver package."""


class FrameError(RigError):
    """A serial frame cannot be built or decoded (the message says which value and why)."""


class CalibrationError(RigError):
    """A camera calibration cannot be computed, read or used."""


__all__ = ["CalibrationError", "ConfigError", "FrameError", "RigError"]
