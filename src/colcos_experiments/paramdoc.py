"""The parameter tables of docs/parameters.md, generated from the settings records."""

from __future__ import annotations

import sys
from pathlib import Path

from colcos_interfaces_py.world import SpeciesConfig, WorldConfig
from colcos_interfaces_py.settings import describe, markdown_table
from colcos_interfaces_py.spec import DEFAULT_SPEC
from colcos_interfaces_py.robot_process import RobotRuntime

BEGIN = "<!-- BEGIN GENERATED TABLES (python -m colcos_experiments.paramdoc --write) -->"
END = "<!-- END GENERATED TABLES -->"
DOC = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def tables() -> str:
    """Markdown of every world key and every robot-spec constant, with sources."""
    return (f"{BEGIN}\n### World (YAML keys; `world.` is the file's top level)\n\n"
            + markdown_table(describe(WorldConfig(), "world"))
            + "\n### A further species (each item of `world.species`; docs/pheromones.md)\n\n"
            + markdown_table(describe(SpeciesConfig(), "world.species[i]"))
            + "\n### Robot spec (`colcos_interfaces_py.spec.RobotSpec`, shared by both sides)\n\n"
            + markdown_table(describe(DEFAULT_SPEC, "spec"))
            + "\n### Robot process (ROS parameters of `colcos-robot`, beside the controller's)"
            "\n\n" + markdown_table(describe(RobotRuntime(), "robot")) + END)


def write(path: Path = DOC) -> None:
    """Replace the generated block of ``path`` with the current tables."""
    text = path.read_text(encoding="utf-8")
    start, end = text.index(BEGIN), text.index(END) + len(END)
    path.write_text(text[:start] + tables() + text[end:], encoding="utf-8")


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        write()
        print(f"updated {DOC}")
    else:
        print(tables())
