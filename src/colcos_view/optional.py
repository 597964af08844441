"""The viewers' optional dependencies: pyproject.toml's extra ``view`` (Rerun's SDK and the
Foxglove SDK), the one line that says how to install it, and the exit status of a command
that lacks it (``colcos-view``, ``colcos-view --live``, ``colcos-foxglove``; deploy.sh
installs the extra when ``colcos-foxglove --check`` exits with it).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from colcos_view.errors import MissingDependencyError

EXTRA = "view"
INSTALL = f"pip install 'colcos[{EXTRA}]' (or COLCOS_EXTRAS={EXTRA} source scripts/setup.sh)"
MISSING_STATUS = 3  # the exit status of a command whose optional dependency is missing
FOXGLOVE = "the Foxglove SDK"
RERUN = "Rerun's SDK"
RERUN_VIEWER = "Rerun's viewer (the rerun command of rerun-sdk)"


def missing(what: str) -> str:
    """The line that says ``what`` is not installed and which command installs it."""
    return f"{what} is not installed: {INSTALL}"


def epilog(what: str) -> str:
    """A command's ``--help`` line for its exit status when ``what`` is missing."""
    return f"exit status {MISSING_STATUS}: {what} is not installed ({INSTALL})"


def require(module: str, what: str) -> ModuleType:
    """Import ``module``; MissingDependencyError with :func:`missing`'s line for ``what`` if
    its package is not installed (another module missing inside it propagates)."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as err:
        if (err.name or "").partition(".")[0] != module.partition(".")[0]:
            raise
        raise MissingDependencyError(missing(what)) from err
