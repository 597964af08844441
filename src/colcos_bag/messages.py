"""The rclpy message class of a ROS type name, for the tools that subscribe or publish a
topic of any type (the recorder, the player, the Foxglove bridge)."""

from __future__ import annotations

import importlib


def message_class(typename: str) -> type[object]:
    """The rclpy message class of ``pkg/msg/Type``: ImportError for a package that is not
    installed, AttributeError for a name that is not its class, ValueError for a name not of
    three parts."""
    package, namespace, name = typename.split("/")
    cls = getattr(importlib.import_module(f"{package}.{namespace}"), name)
    if not isinstance(cls, type):
        raise AttributeError(f"{package}.{namespace}.{name} is not a message class")
    return cls
