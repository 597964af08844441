"""Errors of the contract package."""

from __future__ import annotations


class InterfaceError(Exception):
    """Base of every colcos error (each package's base class derives from it); raised itself
    for a message or name that does not follow the colcos contract."""


class MessageFormatError(InterfaceError):
    """A received message has the wrong size, encoding, names or values."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


class ConfigError(InterfaceError):
    """A configuration key is unknown, of the wrong type or out of range."""
