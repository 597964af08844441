"""ROS parameters declared from settings records: one range and doc for YAML and ROS alike."""

from __future__ import annotations

import dataclasses
import enum
import typing
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from colcos_interfaces_py.errors import ConfigError
from colcos_interfaces_py.settings import Limits

if TYPE_CHECKING:
    from _typeshed import DataclassInstance
    from rclpy.parameter import AllowableParameterValue


@dataclass(frozen=True)
class Knob:
    """A ROS parameter that sets one or more fields (dotted paths) of a settings record."""

    name: str
    paths: tuple[str, ...]
    doc: str = ""


def _field(record: DataclassInstance, dotted: str
           ) -> tuple[dataclasses.Field[object], object, object]:
    *heads, last = dotted.split(".")
    for head in heads:
        record = getattr(record, head)
    fields = {f.name: f for f in dataclasses.fields(record)}
    return fields[last], typing.get_type_hints(type(record))[last], getattr(record, last)


def _ros_value(value: object) -> object:
    return value.value if isinstance(value, enum.Enum) else value


def _descriptor(knob: Knob, field: dataclasses.Field[object], hint: object
                ) -> ParameterDescriptor:
    limits: Limits = field.metadata.get("limits", Limits())
    doc = knob.doc or field.metadata.get("doc", "")
    desc = ParameterDescriptor(name=knob.name, description=doc, read_only=True)
    if hint is float:
        desc.type = ParameterType.PARAMETER_DOUBLE
        if limits.lo is not None and limits.hi is not None:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(limits.lo), to_value=float(limits.hi), step=0.0)]
    elif hint is int:
        desc.type = ParameterType.PARAMETER_INTEGER
        if limits.lo is not None and limits.hi is not None and limits.hi < 2 ** 63:
            desc.integer_range = [IntegerRange(from_value=int(limits.lo),
                                               to_value=int(limits.hi), step=1)]
    elif hint is bool:
        desc.type = ParameterType.PARAMETER_BOOL
    else:
        desc.type = ParameterType.PARAMETER_STRING
        if isinstance(hint, type) and issubclass(hint, enum.Enum):
            desc.additional_constraints = "one of: " + ", ".join(m.value for m in hint)
    return desc


def declare_knobs(node: Node, record: DataclassInstance, knobs: list[Knob]
                  ) -> dict[str, AllowableParameterValue]:
    """Declare each knob with the record's value as default; return what was overridden.

    The result maps dotted paths to the values given by ``-p`` or ``--params-file``.

    Raises:
        ConfigError: a parameter override has the wrong type or is out of range.
    """
    overrides: dict[str, AllowableParameterValue] = {}
    for knob in knobs:
        field, hint, default = _field(record, knob.paths[0])
        try:
            param = node.declare_parameter(knob.name, _ros_value(default),
                                           _descriptor(knob, field, hint))
        except (ParameterException, TypeError, ValueError) as err:
            raise ConfigError(f"parameter {knob.name}: {err}") from err
        if param.value != _ros_value(default):
            overrides.update({path: param.value for path in knob.paths})
    return overrides


def reject_changes(params: list[Parameter]) -> SetParametersResult:
    """Set-parameters callback of nodes whose parameters are fixed for the whole run.

    Register it after the last ``declare_parameter``: it also sees declarations.
    """
    names = ", ".join(p.name for p in params)
    return SetParametersResult(successful=False,
                               reason=f"{names}: read-only while the node runs; restart it")


def refuse_unknown_parameters(node: Node) -> None:
    """A ``-p`` or ``--params-file`` key the node does not declare is an error, not ignored.

    Call it after the node's last ``declare_parameter``.

    Raises:
        ConfigError: naming the first unknown key and the valid ones.
    """
    # rclpy keeps the overrides given for this node; undeclared ones would be dropped silently.
    unknown = sorted(set(node._parameter_overrides) - set(node._parameters))
    if unknown:
        raise ConfigError(f"unknown parameter {unknown[0]!r} of node {node.get_name()!r}; "
                          f"valid: {', '.join(sorted(node._parameters))}")


__all__ = ["ConfigError", "Knob", "declare_knobs", "refuse_unknown_parameters",
           "reject_changes"]
