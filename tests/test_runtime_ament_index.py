"""colcos's packages in an ament index: ament_index_python (what ros2cli uses) finds each
package, its package.xml and its executables, and what ``ros2 run`` executes starts the node."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable
from email.message import Message
from pathlib import Path

import ament_index_python as aip
import pytest

from colcos_runtime import ament_index
from colcos_runtime.ament_index import Executable, Package, Project
from support import BIN, ROOT

SCRIPTS = {
    "colcos_arena": ("arena", "summary"),
    "colcos_bag": ("bag",),
    "colcos_experiments": ("calibrate", "sweep"),
    "colcos_rig": ("display", "serial-bridge", "tracker"),
    "colcos_robot": ("robot",),
    "colcos_runtime": ("ament-index", "discovery-server"),
    "colcos_twin": ("twin",),
    "colcos_view": ("foxglove", "plot", "view"),
}
PACKAGES = sorted([*SCRIPTS, "colcos_interfaces_py"])  # the contract: imported by all of them


@pytest.fixture(scope="module")
def plan() -> tuple[tuple[Package, ...], Project]:
    return ament_index.plan()


@pytest.fixture(scope="module")
def prefix(tmp_path_factory: pytest.TempPathFactory,
           plan: tuple[tuple[Package, ...], Project]) -> Path:
    """A prefix holding colcos's entries only (read-only for the tests that use it)."""
    where = tmp_path_factory.mktemp("prefix")
    ament_index.install(where, *plan)
    return where


FoundIn = Callable[[str], None]


@pytest.fixture
def found_in(monkeypatch: pytest.MonkeyPatch) -> FoundIn:
    """Point ament_index_python (AMENT_PREFIX_PATH) at prefixes for one test."""
    def look_in(prefixes: str) -> None:
        monkeypatch.setenv("AMENT_PREFIX_PATH", prefixes)
    return look_in


def ros2_executables(package: str) -> list[str]:
    """The executables ``ros2 pkg executables`` lists (ros2pkg.api.get_executable_paths)."""
    base = Path(aip.get_package_prefix(package)) / "lib" / package
    return sorted(p.name for p in base.rglob("*") if p.is_file() and os.access(p, os.X_OK))


def tree(where: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(where)): (p.read_bytes(), p.stat().st_mode)
            for p in sorted(where.rglob("*")) if p.is_file()}


def ep(name: str, value: str) -> importlib.metadata.EntryPoint:
    return importlib.metadata.EntryPoint(name, value, "console_scripts")


def test_each_script_is_an_executable_of_its_top_level_package() -> None:
    scripts = [e for e in importlib.metadata.distribution("colcos").entry_points
               if e.group == "console_scripts"]
    found = ament_index.executables(scripts)
    assert {p: tuple(e.name for e in exes) for p, exes in found.items()} == SCRIPTS
    assert found["colcos_robot"] == (
        Executable("robot", "colcos-robot", "colcos_robot.node", "main"),)


@pytest.mark.parametrize("entries, message", [
    ([ep("arena", "colcos_arena.node.main:main")],
     "script 'arena' must be named colcos-<executable>"),
    ([ep("colcos-", "colcos_arena.node.main:main")],
     "script 'colcos-' must be named colcos-<executable>"),
    ([ep("colcos-.hidden", "colcos_arena.x:main")],
     "script 'colcos-.hidden': '.hidden' is no executable's file name"),
    ([ep("colcos-arena", "colcos_arena.node.main:main"), ep("colcos-arena", "colcos_arena.b:f")],
     "scripts 'colcos-arena' and 'colcos-arena' are both executable 'arena' of package "
     "'colcos_arena'"),
])
def test_a_script_that_names_no_executable_or_one_twice_is_refused(
        entries: list[importlib.metadata.EntryPoint], message: str) -> None:
    with pytest.raises(ValueError) as err:
        ament_index.executables(entries)
    assert str(err.value) == message


def test_the_imports_of_a_module_when_it_runs() -> None:
    source = (
        "from __future__ import annotations\n"
        "import typing\nfrom typing import TYPE_CHECKING\n"
        "import rclpy.node, os.path as p\n"
        "from sensor_msgs.msg import Image\n"
        "from . import sibling\nfrom .codec import encode\n"
        "if TYPE_CHECKING:\n    import rerun\nelse:\n    import std_srvs\n"
        "if typing.TYPE_CHECKING:\n    from foxglove import Channel\n"
        "def later():\n    import colcos_bag.reader\n    from std_msgs import msg\n")
    assert ament_index.imported_packages(source) == {
        "__future__", "typing", "rclpy", "os", "sensor_msgs", "std_srvs", "colcos_bag",
        "std_msgs"}


def test_packages_are_those_with_executables_and_the_colcos_packages_they_import(
        tmp_path: Path) -> None:
    sources = {
        "pkg_a": {"__init__.py": '"""Package A: the first.\n\nMore."""\n',
                  "node.py": "import rclpy\nimport numpy\nfrom pkg_b import x\n"},
        "pkg_b": {"__init__.py": '"""Package B,\nno executable."""\n',
                  "sub/deep.py": "def f():\n    from std_msgs.msg import String\n"},
        "pkg_c": {"__init__.py": '"""Imported by no one."""\n'},
    }
    for package, files in sources.items():
        for rel, text in files.items():
            (tmp_path / package / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / package / rel).write_text(text)
    exe = Executable("a", "colcos-a", "pkg_a.node", "main")
    found = ament_index.packages({"pkg_a": (exe,)}, ["pkg_a", "pkg_b", "pkg_c"],
                                 {"rclpy", "std_msgs"}.__contains__, tmp_path.joinpath)
    assert found == (Package("pkg_a", "Package A: the first.", ("pkg_b", "rclpy"), (exe,)),
                     Package("pkg_b", "Package B, no executable.", ("std_msgs",), ()))


def test_ament_index_python_finds_every_package_and_its_executables(
        prefix: Path, found_in: FoundIn) -> None:
    found_in(str(prefix))
    assert aip.get_packages_with_prefixes() == {p: str(prefix) for p in PACKAGES}
    for package in PACKAGES:
        assert aip.get_resource("packages", package) == ("", str(prefix))
        assert aip.get_package_share_directory(package) == str(prefix / "share" / package)
        assert ros2_executables(package) == sorted(SCRIPTS.get(package, ()))
    robot = (prefix / "lib" / "colcos_robot" / "robot").read_text()
    assert robot == (f"#!{sys.executable}\n"
                     "# colcos-robot (colcos_robot.node:main), for ros2 run; written by "
                     "colcos-ament-index\n"
                     "import sys\nfrom colcos_robot.node import main\n"
                     'if __name__ == "__main__":\n    sys.exit(main())\n')


def test_package_xml_names_the_packages_its_modules_import(
        prefix: Path, plan: tuple[tuple[Package, ...], Project]) -> None:
    facts = plan[1]
    xml = ET.parse(prefix / "share" / "colcos_robot" / "package.xml").getroot()
    assert (xml.tag, xml.attrib) == ("package", {"format": "3"})
    assert [(e.tag, e.text, e.attrib) for e in xml if e.tag != "export"] == [
        ("name", "colcos_robot", {}),
        ("version", importlib.metadata.version("colcos"), {}),
        ("description",
         "The robot side: the paper's behaviour controller (plain module) and its ROS node.", {}),
        ("maintainer", facts.maintainer, {"email": facts.email}),
        ("license", facts.licence, {}),
        *(("exec_depend", d, {}) for d in ["colcos_interfaces_py", "colcos_runtime", "rclpy",
                                           "sensor_msgs", "std_srvs"]),
    ]
    export = xml.find("export")
    assert export is not None
    assert [(e.tag, e.text) for e in export] == [("build_type", "ament_python")]
    contract = ET.parse(prefix / "share" / "colcos_interfaces_py" / "package.xml").getroot()
    assert [e.text for e in contract.iter("exec_depend")] == [
        "builtin_interfaces", "diagnostic_msgs", "geometry_msgs", "sensor_msgs"]


def test_every_dependency_is_a_package_of_the_index(
        prefix: Path, found_in: FoundIn) -> None:
    found_in(f"{prefix}{os.pathsep}{sys.prefix}")
    known = aip.get_packages_with_prefixes()
    for package in PACKAGES:
        xml = ET.parse(prefix / "share" / package / "package.xml").getroot()
        deps = [e.text for e in xml.iter("exec_depend")]
        assert deps and [d for d in deps if d not in known] == [], package


def test_project_facts_come_from_the_metadata_or_say_what_is_undeclared() -> None:
    declared = Message()
    declared["Version"] = "1.2.0"
    declared["License-Expression"] = "Apache-2.0"
    declared["Maintainer-email"] = '"Ada Lovelace" <ada@example.org>, Bob <bob@example.org>'
    assert ament_index.project(declared) == Project("1.2.0", "Apache-2.0", "Ada Lovelace",
                                                    "ada@example.org")
    bare = Message()
    bare["Version"] = "0.1.0"
    assert ament_index.project(bare) == Project(
        "0.1.0", "TODO: declare a license in pyproject.toml",
        "TODO: declare maintainers in pyproject.toml", "maintainers@colcos.invalid",
        ("license", "maintainers"))


def test_a_second_install_changes_nothing(
        tmp_path: Path, plan: tuple[tuple[Package, ...], Project]) -> None:
    first = ament_index.install(tmp_path, *plan)
    assert len(first.written) == 3 * len(PACKAGES) + sum(map(len, SCRIPTS.values()))
    before = tree(tmp_path)
    assert ament_index.install(tmp_path, *plan) == ament_index.Changes((), ())
    assert tree(tmp_path) == before


def test_what_is_no_longer_there_is_removed_and_other_packages_are_kept(
        tmp_path: Path, plan: tuple[tuple[Package, ...], Project]) -> None:
    wanted, facts = plan
    ament_index.install(tmp_path, wanted, facts)
    others = {"share/ament_index/resource_index/packages/rclpy": "",
              "share/rclpy/package.xml": "<package/>", "lib/rclpy/tool": "#!/bin/sh\n",
              "lib/colcos_arena/mine.sh": "a user's file\n"}
    for rel, text in others.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    fewer = tuple(dataclasses.replace(p, executables=p.executables[:1])
                  if p.name == "colcos_arena" else p
                  for p in wanted if p.name != "colcos_twin")
    changes = ament_index.install(tmp_path, fewer, facts)
    assert changes == ament_index.Changes(
        ("share/ament_index/resource_index/colcos/colcos_arena",),
        ("lib/colcos_arena/summary", "lib/colcos_twin/twin",
         "share/ament_index/resource_index/colcos/colcos_twin",
         "share/ament_index/resource_index/packages/colcos_twin",
         "share/colcos_twin/package.xml"))
    assert not (tmp_path / "lib" / "colcos_twin").exists()
    assert not (tmp_path / "share" / "colcos_twin").exists()
    assert {rel: (tmp_path / rel).read_text() for rel in others} == others


def test_a_package_another_installation_registered_is_refused(
        tmp_path: Path, plan: tuple[tuple[Package, ...], Project]) -> None:
    marker = tmp_path / "share" / "ament_index" / "resource_index" / "packages" / "colcos_robot"
    marker.parent.mkdir(parents=True)
    marker.touch()
    with pytest.raises(FileExistsError) as err:
        ament_index.install(tmp_path, *plan)
    assert str(err.value) == (f"{marker}: package 'colcos_robot' is registered by another "
                              "installation")
    assert list(tree(tmp_path)) == ["share/ament_index/resource_index/packages/colcos_robot"]


def test_entries_whose_record_was_lost_are_known_by_their_package_xml(
        tmp_path: Path, plan: tuple[tuple[Package, ...], Project]) -> None:
    ament_index.install(tmp_path, *plan)
    records = tmp_path / "share" / "ament_index" / "resource_index" / "colcos"
    for record in records.iterdir():
        record.unlink()
    assert ament_index.install(tmp_path, *plan) == ament_index.Changes(
        tuple(f"share/ament_index/resource_index/colcos/{p}" for p in PACKAGES), ())


def test_the_command_line_reports_what_it_did(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        plan: tuple[tuple[Package, ...], Project]) -> None:
    files = 3 * len(PACKAGES) + sum(map(len, SCRIPTS.values()))
    exes = sum(map(len, SCRIPTS.values()))
    undeclared = plan[1].undeclared
    warning = (f"colcos-ament-index: pyproject.toml declares no {' and no '.join(undeclared)}: "
               "package.xml holds a TODO in its place\n") if undeclared else ""
    for written in (files, 0):
        assert ament_index.main(["--prefix", str(tmp_path)]) == 0
        assert capsys.readouterr() == (
            f"colcos-ament-index: {len(PACKAGES)} packages, {exes} executables in {tmp_path} "
            f"({written} files written, 0 removed)\n", warning)


def test_setup_left_the_venvs_index_complete(
        plan: tuple[tuple[Package, ...], Project]) -> None:
    venv = Path(sys.prefix)
    wanted, facts = plan
    for package in wanted:
        for rel, (content, executable) in ament_index.entries(package, facts,
                                                              sys.executable).items():
            assert (venv / rel).read_text() == content, rel
            assert os.access(venv / rel, os.X_OK) == executable, rel
    owned = venv / "share" / "ament_index" / "resource_index" / "colcos"
    assert sorted(p.name for p in owned.iterdir()) == PACKAGES


def interfaces_table() -> dict[str, tuple[str, ...]]:
    """docs/interfaces.md's table of packages: package -> its executables."""
    text = (ROOT / "docs" / "interfaces.md").read_text(encoding="utf-8")
    section = text[text.index("\n## ROS packages\n"):].split("\n## ")[1]
    rows = [line.split("|")[1:3] for line in section.splitlines() if line.startswith("| `")]
    return {re.findall(r"`(\w+)`", package)[0]: tuple(re.findall(r"`ros2 run \w+ ([\w-]+)`",
                                                                  exes))
            for package, exes in rows}


def test_the_interfaces_page_names_every_package_and_executable() -> None:
    assert interfaces_table() == {p: SCRIPTS.get(p, ()) for p in PACKAGES}


@pytest.mark.parametrize("package, exe", [("colcos_robot", "robot"), ("colcos_arena", "arena")])
def test_what_ros2_run_executes_is_the_console_script(
        prefix: Path, ros_env: dict[str, str], package: str, exe: str) -> None:
    ours = subprocess.run([prefix / "lib" / package / exe, "--help"], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    script = subprocess.run([BIN / f"colcos-{exe}", "--help"], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert (ours.returncode, ours.stderr) == (0, "")
    assert ours.stdout.startswith(f"usage: colcos-{exe} [-h] [--config CONFIG]")
    assert ours.stdout == script.stdout


def test_ros2_run_colcos_robot_starts_the_node_with_its_ros_arguments(
        prefix: Path, ros_env: dict[str, str]) -> None:
    robot = prefix / "lib" / "colcos_robot" / "robot"
    done = subprocess.run([robot, "--ros-args", "-r", "__ns:=/robot_1", "-p", "seed:=-1"],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr == (
        "colcos-robot: parameter seed: Invalid parameter value (-1) for parameter. Reason: "
        "Parameter seed out of range. Min: 0, Max: 9223372036854775807, value: -1: seed\n")
