"""The parameter tables of docs/parameters.md, generated from the settings records."""

from __future__ import annotations

from colcos_arena.config import WorldConfig
from colcos_interfaces_py.settings import describe, markdown_table
from colcos_interfaces_py.spec import DEFAULT_SPEC

BEGIN = "<!-- BEGIN GENERATED TABLES (python -m colcos_arena.paramdoc) -->"
END = "<!-- END GENERATED TABLES -->"


def tables() -> str:
    """Markdown of every world key and every robot-spec constant, with sources."""
    return (f"{BEGIN}\n### World (YAML keys; `world.` is the file's top level)\n\n"
            + markdown_table(describe(WorldConfig(), "world"))
            + "\n### Robot spec (`colcos_interfaces_py.spec.RobotSpec`, shared by both sides)\n\n"
            + markdown_table(describe(DEFAULT_SPEC, "spec")) + END)


if __name__ == "__main__":
    print(tables())
