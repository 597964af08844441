"""Strict configuration records: frozen dataclasses whose fields carry their range and doc.

One declaration serves the YAML loader (unknown keys, wrong types and out-of-range values
are errors naming the key), the ROS parameter descriptors and docs/parameters.md.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from colcos_interfaces_py.errors import ConfigError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


@dataclass(frozen=True)
class Limits:
    """Allowed values of one numeric field: ``lo <= v <= hi`` (``lo < v`` when open)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def check(self, key: str, value: float | int) -> None:
        if not math.isfinite(value):
            raise ConfigError(f"{key} = {value!r}: expected a finite number")
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            raise ConfigError(f"{key} = {value!r}: expected {'>' if self.lo_open else '>='} "
                              f"{self.lo}")
        if self.hi is not None and value > self.hi:
            raise ConfigError(f"{key} = {value!r}: expected <= {self.hi}")

    def text(self) -> str:
        lo = "" if self.lo is None else f"{'>' if self.lo_open else '>='} {self.lo}"
        hi = "" if self.hi is None else f"<= {self.hi}"
        return ", ".join(part for part in (lo, hi) if part)


V = typing.TypeVar("V")
R = typing.TypeVar("R", bound="DataclassInstance")


def setting(default: V, doc: str, *, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False, source: str = "chosen") -> V:
    """A dataclass field with its documentation, allowed range and source (paper or chosen)."""
    meta = {"doc": doc, "limits": Limits(lo, hi, lo_open), "source": source}
    if isinstance(default, (list, dict)):
        raise TypeError("use tuples for defaults of settings")
    return dataclasses.field(default=default, metadata=meta)


def _coerce(value: Any, hint: object, key: str, base: DataclassInstance | None = None
            ) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(value, inner[0], key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} = {value!r}: expected a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key} = {value!r}: expected a list of {len(args)} values")
        return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except ValueError:
            valid = ", ".join(repr(m.value) for m in hint)
            raise ConfigError(f"{key} = {value!r}: expected one of {valid}") from None
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: expected true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} = {value!r}: expected an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} = {value!r}: expected a number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} = {value!r}: expected a string")
        return value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, key, base)
    raise TypeError(f"unsupported setting type {hint!r} for {key}")


def _is_record(value: object) -> typing.TypeGuard[DataclassInstance]:
    """True for a dataclass instance (``dataclasses.is_dataclass`` is also true of the class)."""
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def _check_limits(value: object, limits: Limits, key: str) -> None:
    if isinstance(value, tuple):
        for i, item in enumerate(value):
            _check_limits(item, limits, f"{key}[{i}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        limits.check(key, value)


def from_mapping(cls: type[R], data: Any, where: str, base: R | None = None) -> R:
    """Build the record ``cls`` from a YAML mapping; every key is checked.

    Keys the mapping leaves out keep their values in ``base`` (default: the class's
    defaults), so a partial section of a nested record keeps that record's own defaults.
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} = {data!r}: expected a mapping of keys")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key {where}.{unknown[0]}; valid keys of {where}: "
                          f"{', '.join(sorted(fields))}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        key = f"{where}.{name}"
        default = fields[name].default
        nested_base = default if _is_record(default) else None
        if base is not None and _is_record(getattr(base, name)):
            nested_base = getattr(base, name)
        kwargs[name] = _coerce(value, hints[name], key, nested_base)
        limits = fields[name].metadata.get("limits")
        if limits is not None:
            _check_limits(kwargs[name], limits, key)
    try:
        if base is not None:
            return dataclasses.replace(base, **kwargs)
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where}: {err}") from err


def check_record(record: DataclassInstance, where: str) -> None:
    """Check every field's range of a record built in code (not from YAML)."""
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if _is_record(value):
            check_record(value, f"{where}.{f.name}")
        elif "limits" in f.metadata:
            _check_limits(value, f.metadata["limits"], f"{where}.{f.name}")


def replace_path(record: R, dotted: str, value: Any, where: str) -> R:
    """Copy of ``record`` with the field at ``dotted`` (``trial.seed``) set, type-checked."""
    head, _, rest = dotted.partition(".")
    fields = {f.name: f for f in dataclasses.fields(record)}
    if head not in fields:
        raise ConfigError(f"unknown key {where}.{head}; valid keys of {where}: "
                          f"{', '.join(sorted(fields))}")
    if rest:
        inner = replace_path(getattr(record, head), rest, value, f"{where}.{head}")
        return dataclasses.replace(record, **{head: inner})
    key = f"{where}.{head}"
    coerced = _coerce(value, typing.get_type_hints(type(record))[head], key)
    limits = fields[head].metadata.get("limits")
    if limits is not None:
        _check_limits(coerced, limits, key)
    try:
        return dataclasses.replace(record, **{head: coerced})
    except ConfigError:
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{key}: {err}") from err


def to_plain(record: object) -> Any:
    """YAML/JSON-ready form of a record (enums by value, tuples as lists)."""
    if dataclasses.is_dataclass(record):
        return {f.name: to_plain(getattr(record, f.name)) for f in dataclasses.fields(record)}
    if isinstance(record, enum.Enum):
        return record.value
    if isinstance(record, tuple):
        return [to_plain(v) for v in record]
    return record


def describe(record: DataclassInstance, where: str) -> list[tuple[str, Any, str, str, str]]:
    """(key, value, allowed, source, doc) of every field of ``record``, nested ones flattened."""
    rows: list[tuple[str, Any, str, str, str]] = []
    hints = typing.get_type_hints(type(record))
    for f in dataclasses.fields(record):
        key = f"{where}.{f.name}"
        value = getattr(record, f.name)
        if _is_record(value):
            rows.extend(describe(value, key))
            continue
        limits = f.metadata.get("limits", Limits())
        hint = hints[f.name]
        allowed = limits.text()
        if isinstance(hint, type) and issubclass(hint, enum.Enum):
            allowed = " | ".join(m.value for m in hint)
        rows.append((key, to_plain(value), allowed, f.metadata.get("source", ""),
                     f.metadata.get("doc", "")))
    return rows


def markdown_table(rows: list[tuple[str, Any, str, str, str]]) -> str:
    """The rows of :func:`describe` as a Markdown table."""
    lines = ["| key | default | allowed | source | meaning |", "|---|---|---|---|---|"]
    for key, value, allowed, source, doc in rows:
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        lines.append(f"| `{key}` | {shown} | {allowed} | {source} | {doc} |")
    return "\n".join(lines) + "\n"
