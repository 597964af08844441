"""colcos's packages as ROS packages: their entries in an ament index, so that ``ros2 pkg
list`` names them and ``ros2 run colcos_robot robot`` starts one, wherever a ros2cli sees the
prefix (``AMENT_PREFIX_PATH``).

One source of truth, the installed ``colcos`` distribution: each entry point of
pyproject.toml's ``[project.scripts]`` is an executable (``colcos-arena =
colcos_arena.node.main:main`` is ``arena`` of the package ``colcos_arena``); a package's
dependencies are the ROS packages and colcos packages its modules import (read from its
source, so package.xml follows the code), and the colcos packages they need are registered
too. Plain module, no rclpy: it runs at install time (``colcos-ament-index``, from
``scripts/setup.sh``).

What it writes under the prefix, per package: ``share/ament_index/resource_index/packages/
<pkg>`` (the empty marker ament_index_python looks for), ``share/<pkg>/package.xml``
(format 3), ``lib/<pkg>/<exe>`` (a script that runs the entry point with this Python) and
``share/ament_index/resource_index/colcos/<pkg>``: the files written, so that a later run
removes exactly colcos's entries of a package or an executable no longer there, and never
touches another package's.
"""

from __future__ import annotations

import argparse
import ast
import importlib.metadata
import importlib.util
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from email.message import Message
from pathlib import Path, PurePosixPath
from xml.sax.saxutils import escape, quoteattr

DISTRIBUTION = "colcos"
SCRIPT_PREFIX = "colcos-"
INDEX = PurePosixPath("share", "ament_index", "resource_index")
PACKAGES = INDEX / "packages"
OWNED = INDEX / "colcos"  # a resource type of colcos's own: what it wrote for a package
WRITTEN_BY = "written by colcos-ament-index from pyproject.toml and the package's imports"
NO_LICENCE = "TODO: declare a license in pyproject.toml"
NO_MAINTAINER = ("TODO: declare maintainers in pyproject.toml", "maintainers@colcos.invalid")
# A distribution's metadata: what importlib.metadata reads, or the e-mail message it parses.
Metadata = importlib.metadata.PackageMetadata | Message


@dataclass(frozen=True)
class Executable:
    """One ``[project.scripts]`` entry point as a package's executable."""

    name: str  # robot
    script: str  # colcos-robot
    module: str  # colcos_robot.node
    attr: str  # main


@dataclass(frozen=True)
class Project:
    """What every package.xml takes from the distribution's metadata (pyproject.toml)."""

    version: str
    licence: str
    maintainer: str
    email: str
    undeclared: tuple[str, ...] = ()  # pyproject.toml fields missing (placeholders written)


@dataclass(frozen=True)
class Package:
    """One colcos package as a ROS package."""

    name: str
    description: str
    dependencies: tuple[str, ...]  # sorted: the ROS and colcos packages its modules import
    executables: tuple[Executable, ...]  # sorted by name


@dataclass(frozen=True)
class Changes:
    """What ``install`` did to a prefix (paths relative to it, sorted)."""

    written: tuple[str, ...]
    removed: tuple[str, ...]


def executables(entry_points: Iterable[importlib.metadata.EntryPoint]
                ) -> dict[str, tuple[Executable, ...]]:
    """Executables by package: the entry point's top-level module is the package, the script
    name without ``colcos-`` the executable."""
    found: dict[str, dict[str, Executable]] = {}
    for ep in entry_points:
        if not ep.name.startswith(SCRIPT_PREFIX) or len(ep.name) == len(SCRIPT_PREFIX):
            raise ValueError(f"script {ep.name!r} must be named {SCRIPT_PREFIX}<executable>")
        exe = Executable(ep.name.removeprefix(SCRIPT_PREFIX), ep.name, ep.module, ep.attr)
        if "/" in exe.name or exe.name.startswith("."):
            raise ValueError(f"script {ep.name!r}: {exe.name!r} is no executable's file name")
        package = exe.module.split(".")[0]
        mine = found.setdefault(package, {})
        if exe.name in mine:
            raise ValueError(f"scripts {mine[exe.name].script!r} and {ep.name!r} are both "
                             f"executable {exe.name!r} of package {package!r}")
        mine[exe.name] = exe
    return {p: tuple(sorted(e.values(), key=lambda x: x.name)) for p, e in sorted(found.items())}


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imported_packages(source: str) -> set[str]:
    """Top-level names of the packages ``source`` imports when it runs: lazy imports
    included, relative ones (its own package) and ``if TYPE_CHECKING:`` blocks left out."""
    found: set[str] = set()
    todo: list[ast.AST] = [ast.parse(source)]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.If) and _type_checking(node.test):
            todo += node.orelse
            continue
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
        todo += ast.iter_child_nodes(node)
    return found


def description(source_dir: Path) -> str:
    """A package's description: the first paragraph of its ``__init__`` docstring."""
    doc = ast.get_docstring(ast.parse((source_dir / "__init__.py").read_text(encoding="utf-8")))
    if not doc:
        raise ValueError(f"{source_dir / '__init__.py'} has no docstring to describe it")
    return " ".join(doc.split("\n\n")[0].split())


def registered_in(prefixes: Sequence[Path]) -> Callable[[str], bool]:
    """Whether a name is a package in the ament index of one of ``prefixes``."""
    return lambda name: any((p / PACKAGES / name).is_file() for p in prefixes)


def source_dir(package: str) -> Path:
    """Where an importable package's modules are (without importing it)."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise ValueError(f"package {package!r} of the entry points is not importable")
    return Path(list(spec.submodule_search_locations)[0])


def packages(exes: Mapping[str, tuple[Executable, ...]], colcos: Iterable[str],
             is_ros_package: Callable[[str], bool],
             locate: Callable[[str], Path] = source_dir) -> tuple[Package, ...]:
    """The packages with executables and the colcos packages they import (recursively),
    each with its dependencies: the colcos packages (``colcos``) and ROS packages
    (``is_ros_package``) that its modules import."""
    ours = set(colcos)
    todo = sorted(exes)
    done: dict[str, Package] = {}
    while todo:
        name = todo.pop()
        if name in done:
            continue
        where = locate(name)
        names: set[str] = set()
        for path in sorted(where.rglob("*.py")):
            names |= imported_packages(path.read_text(encoding="utf-8"))
        deps = tuple(sorted(n for n in names - {name} if n in ours or is_ros_package(n)))
        done[name] = Package(name, description(where), deps, exes.get(name, ()))
        todo += [d for d in deps if d in ours and d not in done]
    return tuple(done[n] for n in sorted(done))


def project(metadata: Metadata) -> Project:
    """Version, licence and maintainer from the distribution's metadata; a field that
    pyproject.toml leaves out gets a placeholder and is named in ``undeclared``."""
    licence = _field(metadata, "License-Expression") or _field(metadata, "License")
    maintainer = _person(_field(metadata, "Maintainer-email")
                         or _field(metadata, "Author-email"))
    undeclared = ((() if licence else ("license",))
                  + (() if maintainer else ("maintainers",)))
    name, email = maintainer or NO_MAINTAINER
    return Project(str(metadata["Version"]), licence or NO_LICENCE, name, email, undeclared)


def _field(metadata: Metadata, key: str) -> str | None:
    values = metadata.get_all(key) or []
    return str(values[0]) if values else None


def _person(field: str | None) -> tuple[str, str] | None:
    """(name, email) of the first ``Name <email>`` in a metadata e-mail field."""
    if not field:
        return None
    first = field.split(",")[0].strip()
    if "<" in first and first.endswith(">"):
        name, email = first[:-1].split("<", 1)
        return (name.strip().strip('"') or email, email)
    return (first, first)


def package_xml(package: Package, facts: Project) -> str:
    """The package's package.xml (format 3; ament_python, run dependencies only)."""
    lines = [
        '<?xml version="1.0"?>',
        '<?xml-model href="http://download.ros.org/schema/package_format3.xsd"'
        ' schematypens="http://www.w3.org/2001/XMLSchema"?>',
        '<package format="3">',
        f"  <!-- {WRITTEN_BY} -->",
        f"  <name>{escape(package.name)}</name>",
        f"  <version>{escape(facts.version)}</version>",
        f"  <description>{escape(package.description)}</description>",
        f"  <maintainer email={quoteattr(facts.email)}>{escape(facts.maintainer)}</maintainer>",
        f"  <license>{escape(facts.licence)}</license>",
        *(f"  <exec_depend>{escape(d)}</exec_depend>" for d in package.dependencies),
        "  <export>",
        "    <build_type>ament_python</build_type>",
        "  </export>",
        "</package>",
    ]
    return "\n".join(lines) + "\n"


def launcher(exe: Executable, python: str) -> str:
    """The script ``lib/<pkg>/<exe>``: the entry point run by ``python``, as its console
    script runs it."""
    first, _, rest = exe.attr.partition(".")
    call = f"{first}.{rest}" if rest else first
    return (f"#!{python}\n"
            f"# {exe.script} ({exe.module}:{exe.attr}), for ros2 run; "
            "written by colcos-ament-index\n"
            "import sys\n"
            f"from {exe.module} import {first}\n"
            "if __name__ == \"__main__\":\n"
            f"    sys.exit({call}())\n")


def entries(package: Package, facts: Project, python: str) -> dict[str, tuple[str, bool]]:
    """Every file of one package's entries: relative path -> (content, executable)."""
    files = {str(PACKAGES / package.name): ("", False),
             f"share/{package.name}/package.xml": (package_xml(package, facts), False)}
    for exe in package.executables:
        files[f"lib/{package.name}/{exe.name}"] = (launcher(exe, python), True)
    return files


def _owned(prefix: Path) -> dict[str, list[str]]:
    """The files colcos wrote for each of its packages in ``prefix``, by package."""
    where = prefix / OWNED
    if not where.is_dir():
        return {}
    return {p.name: p.read_text(encoding="utf-8").split()
            for p in sorted(where.iterdir()) if p.is_file()}


def _ours(prefix: Path, package: str) -> bool:
    """Whether ``package`` is unregistered in ``prefix`` or registered by colcos (its
    package.xml says so, should the record of what colcos wrote be lost)."""
    xml = prefix / "share" / package / "package.xml"
    return not (prefix / PACKAGES / package).exists() or (
        xml.is_file() and f"<!-- {WRITTEN_BY} -->" in xml.read_text(encoding="utf-8"))


def _mine(package: str, path: str) -> bool:
    """Whether ``path`` is one colcos may write or remove for ``package``."""
    parts = PurePosixPath(path).parts
    return ".." not in parts and (
        path in (str(PACKAGES / package), str(OWNED / package))
        or (len(parts) >= 3 and parts[:2] in (("share", package), ("lib", package))))


def install(prefix: Path, wanted: Sequence[Package], facts: Project,
            python: str = sys.executable) -> Changes:
    """Make colcos's entries in ``prefix`` exactly ``wanted``: write what differs, remove
    what colcos wrote for a package or executable no longer there. Another package's
    entries are left alone; a package of another's by the name of one of ours is refused
    (FileExistsError)."""
    before = _owned(prefix)
    written: list[str] = []
    removed: list[str] = []
    for package in wanted:
        if package.name not in before and not _ours(prefix, package.name):
            raise FileExistsError(f"{prefix / PACKAGES / package.name}: package "
                                  f"{package.name!r} is registered by another installation")
    for package in wanted:
        files = entries(package, facts, python)
        record = str(OWNED / package.name)
        files[record] = ("".join(f"{p}\n" for p in sorted(files)), False)
        for rel, (content, executable) in sorted(files.items()):
            if _write(prefix / rel, content, executable):
                written.append(rel)
        stale = set(before.get(package.name, ())) - set(files) - {record}
        removed += _remove(prefix, package.name, stale)
    for name in sorted(set(before) - {p.name for p in wanted}):
        removed += _remove(prefix, name, set(before[name]) | {str(OWNED / name)})
    return Changes(tuple(sorted(written)), tuple(sorted(removed)))


def _write(path: Path, content: str, executable: bool) -> bool:
    """Write ``path`` unless it holds ``content`` already; True when written."""
    mode = 0o755 if executable else 0o644
    if path.is_file() and path.read_text(encoding="utf-8") == content:
        if (path.stat().st_mode & 0o777) != mode:
            path.chmod(mode)
            return True
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(content, encoding="utf-8")
    tmp.chmod(mode)
    os.replace(tmp, path)
    return True


def _remove(prefix: Path, package: str, paths: Iterable[str]) -> list[str]:
    """Remove colcos's files ``paths`` of ``package`` and the folders they leave empty."""
    gone = []
    for rel in sorted(paths):
        if not _mine(package, rel):
            raise ValueError(f"{prefix / OWNED / package} lists {rel!r}, which is not one "
                             f"of package {package!r}'s entries")
        path = prefix / rel
        if path.is_file() or path.is_symlink():
            path.unlink()
            gone.append(rel)
        for folder in (prefix / "share" / package, prefix / "lib" / package):
            if path.is_relative_to(folder):
                for parent in (path.parent, *path.parent.parents):
                    if not parent.is_relative_to(folder):
                        break
                    if parent.is_dir() and not any(parent.iterdir()):
                        parent.rmdir()
    return gone


def plan(prefixes: Sequence[Path] = (), distribution: str = DISTRIBUTION
         ) -> tuple[tuple[Package, ...], Project]:
    """The packages of the installed ``distribution`` and its project facts; ROS packages
    are those registered in ``prefixes`` or in this Python's prefix."""
    dist = importlib.metadata.distribution(distribution)
    scripts = [ep for ep in dist.entry_points if ep.group == "console_scripts"]
    colcos = (dist.read_text("top_level.txt") or "").split()
    search = [*prefixes, Path(sys.prefix)]
    return (packages(executables(scripts), colcos, registered_in(search)),
            project(dist.metadata))


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="colcos-ament-index",
        description="register colcos's packages and executables in an ament index "
                    "(ros2 pkg, ros2 run)")
    p.add_argument("--prefix", type=Path, default=Path(sys.prefix),
                   help="the install prefix whose index to write (default: this Python's "
                        "prefix, the venv: %(default)s)")
    args = p.parse_args(argv)
    prefix = args.prefix.absolute()
    try:
        wanted, facts = plan([prefix])
        changes = install(prefix, wanted, facts)
    except (OSError, importlib.metadata.PackageNotFoundError) as err:
        print(f"colcos-ament-index: {err}", file=sys.stderr)
        return 1
    if facts.undeclared:
        print(f"colcos-ament-index: pyproject.toml declares no {' and no '.join(facts.undeclared)}"
              ": package.xml holds a TODO in its place", file=sys.stderr)
    count = sum(len(x.executables) for x in wanted)
    print(f"colcos-ament-index: {len(wanted)} packages, {count} executables in {prefix} "
          f"({len(changes.written)} files written, {len(changes.removed)} removed)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
