"""Errors of the viewer package."""

from __future__ import annotations

from colcos_interfaces_py.errors import InterfaceError


class ViewError(InterfaceError):
    """Base class of errors raised by the viewer package."""


class VideoError(ViewError):
    """A video cannot be written (bad speed-up or rate, no writer, empty trajectory)."""


class MissingDependencyError(ViewError):
    """An optional dependency of a viewer (pyproject.toml's extra ``view``) is not installed."""
