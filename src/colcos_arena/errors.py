"""Errors of the arena package."""

from __future__ import annotations

from colcos_interfaces_py.errors import ConfigError, InterfaceError


class ArenaError(InterfaceError):
    """Base class of errors raised by the arena package."""


class PlacementError(ArenaError):
    """The seeded placement rules cannot be met in the arena."""


class ResultError(ArenaError, ValueError):
    """A result.json that is not a record of this schema (a field missing or malformed)."""


__all__ = ["ArenaError", "ConfigError", "PlacementError", "ResultError"]
