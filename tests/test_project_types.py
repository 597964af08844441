"""src/ passes mypy's strict check, with the configuration in pyproject.toml."""

from __future__ import annotations

import subprocess
import sys

from support import ROOT


def test_src_passes_mypy_strict() -> None:
    done = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, f"mypy exited with {done.returncode}:\n{done.stdout}{done.stderr}"
