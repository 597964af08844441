"""One error hierarchy: every package's errors are InterfaceErrors, and docs/architecture.md's
error table names each of them (and only classes that exist)."""

from __future__ import annotations

import importlib
import inspect
import re

from colcos_interfaces_py.errors import InterfaceError
from support import ROOT

SRC = ROOT / "src"


def _package_errors() -> dict[str, type[BaseException]]:
    """Every exception class that a package's ``errors.py`` defines, by name."""
    found: dict[str, type[BaseException]] = {}
    for path in sorted(SRC.glob("colcos_*/errors.py")):
        module = importlib.import_module(f"{path.parent.name}.errors")
        for name, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == module.__name__:
                found[name] = cls
    return found


def _table_classes() -> set[str]:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text[text.index("\n## Errors\n"):]
    rows = [line for line in section.splitlines()[1:] if line.startswith("| `")]
    # The first cell's classes; "(a `RuntimeError`)" names the base of one outside the tree.
    cells = [re.sub(r"\(.*?\)", "", row.split("|")[1]) for row in rows]
    return {name for cell in cells for name in re.findall(r"`(\w+)`", cell)}


def test_every_package_error_is_an_interface_error():
    errors = _package_errors()
    assert {"BagError", "TwinError", "RigError", "SweepError", "ArenaError"} <= set(errors)
    assert sorted(n for n, cls in errors.items() if not issubclass(cls, InterfaceError)) == []


def test_the_error_table_names_every_package_error_and_only_classes_that_exist():
    errors = set(_package_errors())
    named = _table_classes()
    assert sorted(errors - named) == []
    assert sorted(named - errors) == ["PortInUseError"]
    from colcos_runtime.discovery import PortInUseError
    assert issubclass(PortInUseError, RuntimeError)
