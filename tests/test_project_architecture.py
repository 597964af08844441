"""The house of docs/architecture.md: every module belongs to one part, and imports only
the parts its row allows (scanned from the source, lazy imports included)."""

from __future__ import annotations

import ast
import re
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

import pytest

from support import ROOT

SRC = ROOT / "src"
ROS_MESSAGES = ("rclpy", "builtin_interfaces", "geometry_msgs", "sensor_msgs", "std_msgs",
                "std_srvs", "rosgraph_msgs", "diagnostic_msgs", "rcl_interfaces")
NODE_ONLY = ("rclpy",)
# The lab's heavy dependencies (cluster, calibration) and the viewers' SDKs: no arena, robot,
# driver or bag process loads them, and neither of the two loads the other's.
LAB_ONLY = ("dask", "distributed", "optuna")
VIEW_ONLY = ("rerun", "foxglove")
HEAVY = LAB_ONLY + VIEW_ONLY


@dataclass(frozen=True)
class Part:
    """A part of the system: its modules (a module belongs to the part with the longest
    matching prefix), the parts it may import, and packages it never imports."""

    name: str
    modules: tuple[str, ...]
    imports: tuple[str, ...]
    never: tuple[str, ...] = ()


# The table docs/architecture.md shows (test_the_document_shows_this_table keeps them equal).
PARTS = (
    Part("contract", ("colcos_interfaces_py",), (), NODE_ONLY + HEAVY),
    Part("runtime", ("colcos_runtime",), ("contract",), HEAVY),
    Part("world", ("colcos_arena",), ("contract",), ROS_MESSAGES + HEAVY),
    Part("brain", ("colcos_robot.controller",), ("contract",),
         ROS_MESSAGES + HEAVY),
    Part("arena node", ("colcos_arena.node", "colcos_arena.summary"),
         ("world", "contract", "runtime"), HEAVY),
    Part("robot node", ("colcos_robot",),
         ("brain", "contract", "runtime"), HEAVY),
    Part("lab", ("colcos_experiments",), ("world", "brain", "contract"),
         NODE_ONLY + VIEW_ONLY),
    Part("bag", ("colcos_bag",), ("contract", "runtime"), HEAVY),
    Part("rig", ("colcos_rig",), ("contract", "runtime"), HEAVY),
    Part("twin", ("colcos_twin",), ("world", "rig", "contract", "runtime"), HEAVY),
    Part("viewer", ("colcos_view",), ("world", "brain", "contract", "runtime", "bag"),
         LAB_ONLY),
)
BY_NAME = {p.name: p for p in PARTS}


def part_of(module: str) -> Part | None:
    """The part owning ``module`` (longest prefix), None for a module of no colcos part."""
    best: tuple[int, Part | None] = (0, None)
    for part in PARTS:
        for prefix in part.modules:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best[0]:
                best = (len(prefix), part)
    return best[1]


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imported(source: str, module: str) -> list[tuple[int, str]]:
    """(line, module) of every import in ``source`` (relative imports resolved)."""
    out = []
    package = module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            if base.startswith("colcos_") and "." not in base:  # from colcos_x import mod
                out += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
            else:
                out.append((node.lineno, base))
    return out


def violations(source: str, module: str, where: str) -> list[str]:
    """What in ``source`` (the module ``module``, shown as ``where``) breaks the house."""
    mine = part_of(module)
    if mine is None:
        return [f"{where}: module {module} belongs to no part of docs/architecture.md"]
    found = []
    for line, name in imported(source, module):
        top = name.split(".")[0]
        if top in mine.never:
            found.append(f"{where}:{line}: {mine.name} imports {name}, which it never may")
        if not top.startswith("colcos_"):
            continue
        theirs = part_of(name) or part_of(top)
        if theirs is None:
            found.append(f"{where}:{line}: {name} belongs to no part")
        elif theirs is not mine and theirs.name not in mine.imports:
            found.append(f"{where}:{line}: {mine.name} ({module}) imports {theirs.name} "
                         f"({name}); {mine.name} may import "
                         + (", ".join(mine.imports) or "no other part"))
    return found


def source_files() -> list[Path]:
    return sorted(SRC.glob("colcos_*/**/*.py"))


def test_every_module_keeps_to_its_part() -> None:
    found = []
    for path in source_files():
        found += violations(path.read_text(encoding="utf-8"), module_name(path),
                            str(path.relative_to(ROOT)))
    assert found == []


def test_every_part_owns_modules() -> None:
    owners = {part_of(module_name(p)) for p in source_files()}
    assert {p.name for p in PARTS} == {p.name for p in owners if p is not None}


@pytest.mark.parametrize("module, source, expected", [
    ("colcos_arena.field", "import numpy\nfrom colcos_robot import controller\n",
     ["src/x.py:2: world (colcos_arena.field) imports brain (colcos_robot.controller); "
      "world may import contract"]),
    ("colcos_robot.controller", "def f():\n    from colcos_arena.trial import Simulation\n",
     ["src/x.py:2: brain (colcos_robot.controller) imports world (colcos_arena.trial); "
      "brain may import contract"]),
    ("colcos_interfaces_py.world", "import rclpy.qos\n",
     ["src/x.py:1: contract imports rclpy.qos, which it never may"]),
    ("colcos_interfaces_py.codec", "from colcos_runtime import qos\n",
     ["src/x.py:1: contract (colcos_interfaces_py.codec) imports runtime (colcos_runtime.qos); "
      "contract may import no other part"]),
    ("colcos_arena.sensors", "from sensor_msgs.msg import Image\n",
     ["src/x.py:1: world imports sensor_msgs.msg, which it never may"]),
    ("colcos_experiments.sweep", "from colcos_bag.reader import read_messages\n",
     ["src/x.py:1: lab (colcos_experiments.sweep) imports bag (colcos_bag.reader); "
      "lab may import world, brain, contract"]),
    ("colcos_view.scene", "from colcos_experiments import engine\n",
     ["src/x.py:1: viewer (colcos_view.scene) imports lab (colcos_experiments.engine); "
      "viewer may import world, brain, contract, runtime, bag"]),
    ("colcos_experiments.sweep", "from colcos_view.scene import scene_at\n",
     ["src/x.py:1: lab (colcos_experiments.sweep) imports viewer (colcos_view.scene); "
      "lab may import world, brain, contract"]),
    ("colcos_experiments.engine", "import rerun\n",
     ["src/x.py:1: lab imports rerun, which it never may"]),
    ("colcos_view.rerun_log", "import rerun\nimport foxglove\n", []),
    ("colcos_robot.node", "from colcos_experiments import engine\n",
     ["src/x.py:1: robot node (colcos_robot.node) imports lab (colcos_experiments.engine); "
      "robot node may import brain, contract, runtime"]),
    ("colcos_arena.node.answers", "from colcos_arena import trial\nfrom . import status\n",
     []),
    ("colcos_robot.node", "def f():\n    import distributed\n",
     ["src/x.py:2: robot node imports distributed, which it never may"]),
    ("colcos_experiments.cluster", "import distributed\nimport optuna\n", []),
    ("colcos_newthing", "x = 1\n",
     ["src/x.py: module colcos_newthing belongs to no part of docs/architecture.md"]),
])
def test_the_checker_names_file_line_and_rule(module: str, source: str,
                                              expected: list[str]) -> None:
    assert violations(source, module, "src/x.py") == expected


def _document_table() -> list[tuple[str, str, str, str]]:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    start = text.index("<!-- parts table -->")
    rows = []
    for line in text[start:].splitlines()[1:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] in ("part", "---"):
            continue
        rows.append(tuple(cells))
    return rows


def _cell(names: tuple[str, ...]) -> str:
    return ", ".join(f"`{n}`" for n in names) if names else "-"


def test_the_document_shows_this_table() -> None:
    expected = [(p.name, _cell(p.modules), ", ".join(p.imports) or "-", _cell(p.never))
                for p in PARTS]
    assert _document_table() == expected


def test_the_document_names_only_modules_that_exist() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    modules = {module_name(p) for p in source_files()}
    named = set(re.findall(r"`(colcos_[a-z_]+(?:\.[a-z_]+)+)", text))
    functions = {n for n in named if n not in modules and n.rsplit(".", 1)[0] in modules}
    assert sorted(named - modules - functions) == []


def module_imports(source: str, module: str, is_package: bool,
                   modules: Collection[str]) -> list[tuple[int, str]]:
    """(line, module) of every colcos module that ``source`` imports, lazy and type-only
    imports too: relative ones resolved, ``from pkg import mod`` to ``pkg.mod`` where that
    is a module, else to the longest prefix of the name that is one."""
    package = module if is_package else module.rpartition(".")[0]

    def known(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [known(alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [known(f"{base}.{alias.name}") if f"{base}.{alias.name}" in modules
                       else known(base) for alias in node.names]
        else:
            continue
        out += [(node.lineno, t) for t in targets if t is not None and t != module]
    return sorted(out)


def import_circles(graph: Mapping[str, Mapping[str, str]]) -> list[str]:
    """Each import circle of ``graph`` (module -> {imported module: "file:line"}) as
    ``a -> b -> a (file:line, file:line)``: the shortest circle through each module that
    lies on one, each circle once, starting at its least module."""
    circles = set()
    for start in sorted(graph):
        # Breadth first from start's imports back to start: the shortest circle through it.
        paths = {start: [start]}
        frontier = [start]
        found: list[str] | None = None
        while frontier and found is None:
            step = []
            for here in frontier:
                for there in sorted(graph.get(here, {})):
                    if there == start:
                        found = paths[here] + [start]
                        break
                    if there not in paths:
                        paths[there] = paths[here] + [there]
                        step.append(there)
                if found is not None:
                    break
            frontier = step
        if found is not None:
            ring = found[:-1]
            least = ring.index(min(ring))
            ring = ring[least:] + ring[:least]
            circles.add(tuple(ring + [ring[0]]))
    return [" -> ".join(c) + " (" + ", ".join(graph[a][b] for a, b in zip(c, c[1:])) + ")"
            for c in sorted(circles)]


def src_import_graph() -> dict[str, dict[str, str]]:
    """Every colcos module of src/ -> {module it imports: "file:line" of the first such
    import}."""
    files = {module_name(p): p for p in source_files()}
    graph: dict[str, dict[str, str]] = {}
    for module, path in files.items():
        edges = graph.setdefault(module, {})
        where = str(path.relative_to(ROOT))
        for line, target in sorted(module_imports(path.read_text(encoding="utf-8"), module,
                                                  path.name == "__init__.py", files)):
            edges.setdefault(target, f"{where}:{line}")
    return graph


def test_no_module_of_src_is_in_an_import_circle() -> None:
    assert import_circles(src_import_graph()) == []


def test_the_import_graph_resolves_relative_lazy_and_from_package_imports() -> None:
    modules = {"colcos_a", "colcos_a.b", "colcos_a.c", "colcos_a.sub", "colcos_a.sub.d"}
    source = ("import colcos_a.b.thing\nfrom colcos_a import c, helper\n"
              "def f():\n    from . import d\n    from .d import x\n"
              "from ..b import nothing\nimport numpy\n")
    assert module_imports(source, "colcos_a.sub.e", False, modules) == [
        (1, "colcos_a.b"), (2, "colcos_a"), (2, "colcos_a.c"), (4, "colcos_a.sub.d"),
        (5, "colcos_a.sub.d"), (6, "colcos_a.b")]
    assert module_imports("from . import d\n", "colcos_a.sub", True, modules) == [
        (1, "colcos_a.sub.d")]


def test_a_circle_is_named_with_each_import_once() -> None:
    graph = {"a": {"b": "src/a.py:3"}, "b": {"c": "src/b.py:5", "a": "src/b.py:9"},
             "c": {"a": "src/c.py:2", "d": "src/c.py:4"}, "d": {}, "e": {"e2": "src/e.py:1"},
             "e2": {"e": "src/e2.py:8"}}
    assert import_circles(graph) == [
        "a -> b -> a (src/a.py:3, src/b.py:9)",
        "a -> b -> c -> a (src/a.py:3, src/b.py:5, src/c.py:2)",
        "e -> e2 -> e (src/e.py:1, src/e2.py:8)"]
    assert import_circles({"a": {"b": "x:1"}, "b": {"c": "y:1"}, "c": {}}) == []


NODE_MODULE_LINES = 300  # a node module is ROS wiring: its logic lives in plain modules


def node_classes(source: str) -> list[str]:
    """The classes in ``source`` that subclass rclpy's ``Node`` (by its imported name)."""
    return [node.name for node in ast.walk(ast.parse(source)) if isinstance(node, ast.ClassDef)
            and any(isinstance(b, ast.Name) and b.id == "Node" for b in node.bases)]


def test_the_node_finder_sees_a_node_class_and_no_other() -> None:
    assert node_classes("from rclpy.node import Node\nclass A(Node):\n    pass\n"
                        "class B(dict):\n    pass\n") == ["A"]


def test_no_node_module_is_over_300_lines() -> None:
    long = []
    nodes = 0
    for path in source_files():
        text = path.read_text(encoding="utf-8")
        if node_classes(text):
            nodes += 1
            lines = len(text.splitlines())
            if lines > NODE_MODULE_LINES:
                long.append(f"{path.relative_to(ROOT)}: {lines} lines")
    assert nodes >= 10  # the arena, robot, drivers, bag tools, twin and viewers
    assert long == []
