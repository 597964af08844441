"""Errors of the bag package: one base class, messages that name the offending value."""

from __future__ import annotations

from colcos_interfaces_py.errors import InterfaceError


class BagError(InterfaceError):
    """Base class: a bag cannot be written, read, played or recovered."""


class NotABagError(BagError):
    """A path is not a rosbag2 directory (or has no readable MCAP storage)."""


class DefinitionNotFoundError(BagError):
    """No .msg definition of a message type (or one of its fields) was found."""


class BagFormatError(BagError):
    """A bag's metadata.yaml or MCAP file does not follow the rosbag2 format."""
