"""Errors of the twin."""

from __future__ import annotations

from colcos_interfaces_py.errors import ConfigError, InterfaceError


class TwinError(InterfaceError):
    """Base of the twin's errors."""


class TwinConfigError(TwinError, ConfigError):
    """A twin configuration it cannot honour (the value and what was expected)."""
