"""Message definitions as rosbag2 embeds them in MCAP schemas (encoding ``ros2msg``).

The text of a type is its .msg file followed, for every dependency not seen yet (sorted,
depth first), by a line of 80 ``=``, a line ``MSG: pkg/Type`` and that type's .msg text;
the same rule as rosbag2_storage_mcap's message_definition_cache. The .msg files come from
the ``share/<pkg>/msg`` directories of the installed ROS packages (the venv's ``share`` and
every prefix in ``AMENT_PREFIX_PATH``).
"""

from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces.typing import Typesdict
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.store import Typestore

from colcos_bag.errors import DefinitionNotFoundError

SEPARATOR = "=" * 80
_TYPENAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8",
                         "int16", "uint16", "int32", "uint32", "int64", "uint64", "string"})
_MAX_DEPTH = 50


def share_dirs() -> list[Path]:
    """Where ``<pkg>/msg/<Type>.msg`` files are looked up, in order."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs = [Path(p) / "share" for p in prefixes] + [Path(sys.prefix) / "share"]
    return list(dict.fromkeys(dirs))


def split_type(typename: str) -> tuple[str, str, str]:
    """(package, namespace, name) of ``pkg/msg/Type`` or ``pkg/Type``."""
    match = _TYPENAME.match(typename)
    if match is None:
        raise DefinitionNotFoundError(
            f"message type {typename!r} is not of the form package/msg/Type")
    return match.group(1), match.group(2) or "msg", match.group(3)


@lru_cache(maxsize=None)
def msg_text(typename: str) -> str:
    """The .msg file of one type, as installed."""
    package, namespace, name = split_type(typename)
    for share in share_dirs():
        path = share / package / namespace / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise DefinitionNotFoundError(
        f"no definition of {typename!r}: {package}/{namespace}/{name}.msg is in none of "
        f"{', '.join(str(d) for d in share_dirs())}")


def dependencies(text: str, package: str) -> list[str]:
    """Sorted ``pkg/Type`` names of the non-primitive field types of a .msg text."""
    found: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        kind = match.group(1)
        if kind in _PRIMITIVES:
            continue
        found.add(kind if "/" in kind else f"{package}/{kind}")
    return sorted(found)


@lru_cache(maxsize=None)
def full_definition(typename: str) -> str:
    """The concatenated definition of ``typename`` with all its dependencies."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFoundError(f"definition of {typename!r} nests deeper than "
                                          f"{_MAX_DEPTH} levels")
        text = msg_text(name)
        result = text
        for dep in dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(typename, _MAX_DEPTH)


def parse_definition(typename: str, definition: str) -> Typesdict:
    """rosbags type dictionary of a concatenated ``ros2msg`` definition."""
    types: Typesdict = {}
    sections = definition.split(f"{SEPARATOR}\n")
    types.update(get_types_from_msg(sections[0], typename))
    for section in sections[1:]:
        header, _, body = section.partition("\n")
        if not header.startswith("MSG: "):
            continue
        package, namespace, name = split_type(header[5:].strip())
        types.update(get_types_from_msg(body, f"{package}/{namespace}/{name}"))
    return types


def register(store: Typestore, typename: str, definition: str) -> None:
    """Register a type (and its dependencies) from its definition in a rosbags typestore."""
    if typename not in store.fielddefs:
        store.register(parse_definition(typename, definition))


@lru_cache(maxsize=None)
def type_hash(typename: str) -> str:
    """The RIHS01 type description hash of an installed type (``RIHS01_<hex>``)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.EMPTY)
    register(store, typename, full_definition(typename))
    return store.hash_rihs01(typename)
