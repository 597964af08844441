"""The viewers' optional extra ``view`` (colcos_view.optional): without it every command that
needs it names the command that installs it and exits 3, deploy.sh --foxglove installs it
through scripts/setup.sh before anything starts, and what needs no extra (colcos-plot
--video) works without it. "Without it" is this venv with an import blocker: a
sitecustomize.py on PYTHONPATH whose meta-path finder refuses ``foxglove`` and ``rerun``."""

from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

import pytest

from colcos_view import optional
from colcos_view.errors import MissingDependencyError
from engine_runs import engine_run_dir
from support import BIN, ROOT

INSTALL = "pip install 'colcos[view]' (or COLCOS_EXTRAS=view source scripts/setup.sh)"
FOXGLOVE_LINE = f"colcos-foxglove: the Foxglove SDK is not installed: {INSTALL}"
RERUN_LINE = f"colcos-view: Rerun's SDK is not installed: {INSTALL}"
BLOCKER = '''import sys


class RefuseViewers:
    """Refuses the viewers' SDKs, as a venv without the extra would."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name.partition(".")[0] in ("foxglove", "rerun"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, RefuseViewers())
'''


@pytest.fixture
def without_extra(tmp_path: Path) -> dict[str, str]:
    """An environment in which ``foxglove`` and ``rerun`` cannot be imported."""
    blocker = tmp_path / "blocker"
    blocker.mkdir()
    (blocker / "sitecustomize.py").write_text(BLOCKER, encoding="utf-8")
    env = dict(os.environ)
    env["PYTHONPATH"] = str(blocker)
    env["PATH"] = f"{BIN}:{env.get('PATH', '')}"
    return env


def _run(argv: list[str], env: dict[str, str], timeout: float = 60.0
         ) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT)


# --- colcos_view.optional -----------------------------------------------------------------

def test_the_install_line_names_the_extra_and_the_setup_script() -> None:
    assert optional.INSTALL == INSTALL
    assert optional.missing("the Foxglove SDK") == (
        f"the Foxglove SDK is not installed: {INSTALL}")
    assert optional.epilog("Rerun's SDK") == (
        f"exit status 3: Rerun's SDK is not installed ({INSTALL})")
    assert optional.MISSING_STATUS == 3


def test_require_imports_a_present_module_and_names_a_missing_one(tmp_path: Path,
                                                                  monkeypatch) -> None:
    assert optional.require("json", "JSON") is __import__("json")
    with pytest.raises(MissingDependencyError) as missing:
        optional.require("colcos_no_such_sdk.sub", "the SDK")
    assert str(missing.value) == f"the SDK is not installed: {INSTALL}"
    assert isinstance(missing.value.__cause__, ModuleNotFoundError)
    # A present package that fails on another missing module is a broken install, not a
    # missing extra: that error propagates as it is.
    (tmp_path / "colcos_broken_sdk.py").write_text("import colcos_absent_dependency\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ModuleNotFoundError) as broken:
        optional.require("colcos_broken_sdk", "the broken SDK")
    assert broken.value.name == "colcos_absent_dependency"


# --- the commands without the extra -------------------------------------------------------

@pytest.mark.parametrize("argv, line", [
    (["colcos-foxglove"], FOXGLOVE_LINE),
    (["colcos-foxglove", "--check"], FOXGLOVE_LINE),
    (["colcos-view", "runs/any"], RERUN_LINE),
    (["colcos-view", "--live"], RERUN_LINE),
])
def test_a_command_without_its_sdk_prints_the_install_line_and_exits_3(
        without_extra: dict[str, str], argv: list[str], line: str) -> None:
    done = _run([str(BIN / argv[0]), *argv[1:]], without_extra)
    assert (done.returncode, done.stdout, done.stderr) == (3, "", line + "\n")


def test_colcos_foxglove_check_passes_with_the_sdk_and_refuses_a_bad_world(
        tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{BIN}:{os.environ.get('PATH', '')}"}
    done = _run([str(BIN / "colcos-foxglove"), "--check"], env)
    assert (done.returncode, done.stdout, done.stderr) == (0, "", "")
    bad = _run([str(BIN / "colcos-foxglove"), "--check", "--world", str(tmp_path / "no.yaml")],
               env)
    assert (bad.returncode, bad.stderr) == (2, (
        f"colcos-foxglove: --world {tmp_path / 'no.yaml'}: no such file (expected a world "
        "YAML, e.g. RUN_DIR/world.yaml)\n"))


@pytest.mark.parametrize("argv, what", [
    (["colcos-foxglove"], "the Foxglove SDK"),
    (["colcos-view"], "Rerun's SDK"),
    (["colcos-view", "--live"], "Rerun's SDK"),
])
def test_help_documents_exit_status_3(argv: list[str], what: str) -> None:
    env = {**os.environ, "COLUMNS": "200"}
    done = _run([str(BIN / argv[0]), *argv[1:], "--help"], env)
    assert done.returncode == 0, done.stderr
    assert f"exit status 3: {what} is not installed ({INSTALL})" in done.stdout.splitlines()


def test_colcos_plot_video_needs_no_extra(without_extra: dict[str, str],
                                          tmp_path: Path) -> None:
    run = engine_run_dir(tmp_path / "run", {"robots.count": 1, "arena.pixels_x": 192,
                                            "arena.pixels_y": 108}, 10.0, 1)
    out = tmp_path / "figs"
    done = _run([str(BIN / "colcos-plot"), str(run), "-o", str(out), "--video", "--speedup",
                 "100", "--fps", "10", "--video-width", "64"], without_extra)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["heatmap.png", "trajectories.png",
                                                     "trial.mp4"]


# --- scripts/setup.sh's decision ----------------------------------------------------------

def _setup(venv: Path, extras: str | None) -> str:
    """What ``source scripts/setup.sh`` would do for ``venv`` (COLCOS_SETUP_DRY_RUN=1)."""
    env = {k: v for k, v in os.environ.items() if k != "COLCOS_EXTRAS"}
    env.update({"COLCOS_VENV": str(venv), "COLCOS_SETUP_DRY_RUN": "1"})
    if extras is not None:
        env["COLCOS_EXTRAS"] = extras
    done = subprocess.run(["bash", "-c", 'source scripts/setup.sh && echo "sourced"'], env=env,
                          capture_output=True, text=True, timeout=30, cwd=ROOT)
    assert (done.returncode, done.stderr) == (0, ""), done.stderr
    return done.stdout


@pytest.fixture
def venv(tmp_path: Path) -> Path:
    """A venv as setup.sh sees one (bin/python), with nothing installed."""
    path = tmp_path / "venv"
    (path / "bin").mkdir(parents=True)
    (path / "bin" / "python").write_text("#!/bin/sh\nexit 1\n")
    (path / "bin" / "python").chmod(0o755)
    return path


def _stamp(venv: Path, extras: str, digest: str | None = None) -> None:
    if digest is None:
        digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    (venv / ".colcos-installed").write_text(f"{digest} {extras}\n")


def _would(venv: Path, target: str) -> str:
    pip = f"{venv}/bin/python -m pip install --quiet"
    return (f"colcos: would run: {pip} --upgrade pip\n"
            f"colcos: would run: {pip} -e {target}\nsourced\n")


def test_setup_installs_everything_without_a_stamp(venv: Path) -> None:
    assert _setup(venv, None) == _would(venv, str(ROOT))
    assert _setup(venv, "view") == _would(venv, f"{ROOT}[view]")
    assert not (venv / ".colcos-installed").exists()  # a dry run writes nothing


def test_setup_adds_a_missing_extra_to_those_installed(venv: Path) -> None:
    _stamp(venv, "")
    assert _setup(venv, None) == f"colcos: nothing to install: colcos is installed in {venv}\n" \
                                 "sourced\n"
    assert _setup(venv, "view") == _would(venv, f"{ROOT}[view]")
    _stamp(venv, "bench")
    assert _setup(venv, "view") == _would(venv, f"{ROOT}[bench,view]")


def test_setup_installs_nothing_once_the_extra_is_in(venv: Path) -> None:
    _stamp(venv, "view")
    nothing = f"colcos: nothing to install: colcos[view] is installed in {venv}\nsourced\n"
    assert _setup(venv, "view") == nothing
    assert _setup(venv, None) == nothing
    assert _setup(venv, "") == nothing


def test_setup_reinstalls_when_pyproject_changed(venv: Path) -> None:
    _stamp(venv, "view", digest="0" * 64)
    assert _setup(venv, None) == _would(venv, str(ROOT))
    assert _setup(venv, "view") == _would(venv, f"{ROOT}[view]")


def test_setup_would_create_a_missing_venv(tmp_path: Path) -> None:
    venv = tmp_path / "absent"
    out = _setup(venv, "view").splitlines()
    assert out[0].startswith(f"colcos: would create {venv} with ")  # then PYTHON or python3.11
    assert "\n".join(out[1:]) + "\n" == _would(venv, f"{ROOT}[view]")
    assert not venv.exists()


# --- deploy.sh --foxglove -----------------------------------------------------------------

def test_deploy_foxglove_without_the_sdk_prints_the_line_before_anything_starts(
        ros_env: dict[str, str], without_extra: dict[str, str], tmp_path: Path) -> None:
    env = {**ros_env, "PYTHONPATH": without_extra["PYTHONPATH"]}
    out = tmp_path / "run"
    # In setup.sh's venv (whose stamp has the extra: setup.sh installs nothing), and with
    # colcos installed elsewhere (no setup.sh venv: nothing to install into).
    for venv in (None, str(tmp_path / "no-venv")):
        run_env = env if venv is None else {**env, "COLCOS_VENV": venv}
        done = _run([str(ROOT / "scripts" / "deploy.sh"), "--foxglove", "--robots", "1",
                     "--out", str(out)], run_env)
        says = ("deploy: --foxglove needs the Foxglove SDK (colcos's extra 'view': about "
                "790 MB, 270 MB to download); scripts/setup.sh installs what is missing\n")
        assert (done.returncode, done.stdout) == (3, says if venv is None else "")
        assert done.stderr.splitlines()[-1] == FOXGLOVE_LINE
        assert not out.exists()  # nothing started, no run directory


VIEWER_BLOCKER = '''import importlib.machinery
import sys


class NoViewer:
    """The rerun-sdk wheel without its viewer executable (rerun_cli has no file)."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        return importlib.machinery.ModuleSpec(name, None) if name == "rerun_cli" else None


sys.meta_path.insert(0, NoViewer())
'''


def test_colcos_view_without_the_viewer_says_so_before_reading_the_run(tmp_path: Path) -> None:
    blocker = tmp_path / "blocker"
    blocker.mkdir()
    (blocker / "sitecustomize.py").write_text(VIEWER_BLOCKER, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(blocker)}
    missing = tmp_path / "no-run"
    done = _run([str(BIN / "colcos-view"), str(missing)], env)
    assert (done.returncode, done.stdout, done.stderr) == (
        3, "", f"colcos-view: Rerun's viewer (the rerun command of rerun-sdk) is not installed:"
        f" {INSTALL}\n")
    # --save needs no viewer: the run is read (here: there is none).
    saved = _run([str(BIN / "colcos-view"), str(missing), "--save", str(tmp_path / "r.rrd")],
                 env)
    assert (saved.returncode, saved.stderr) == (
        2, f"colcos-view: {missing}: no result.json (not a run directory?)\n")
