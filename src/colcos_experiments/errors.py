"""Errors of the experiments package."""

from __future__ import annotations

from colcos_interfaces_py.errors import InterfaceError


class SweepError(InterfaceError):
    """A sweep specification is invalid (unknown key, empty range, too many robots...)."""
