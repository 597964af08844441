"""What tests share besides fixtures: the project's paths and the processes a test starts.

Tests import these from here (``from support import BIN``); conftest.py holds the fixtures.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


class Processes:
    """Processes a test starts, each in its own session; all are gone at teardown."""

    def __init__(self, env: dict[str, str], logs: Path) -> None:
        self.env = env
        self.logs = logs
        self.started: list[subprocess.Popen[bytes]] = []

    def start(self, name: str, argv: list[str], **kwargs: object) -> subprocess.Popen[bytes]:
        log = open(self.logs / f"{name}.log", "wb")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, cwd=ROOT, **kwargs)  # type: ignore[call-overload]
        proc.log_path = self.logs / f"{name}.log"  # type: ignore[attr-defined]
        self.started.append(proc)
        return proc

    def run(self, argv: list[str], timeout: float) -> subprocess.CompletedProcess[str]:
        """Run to completion (own session, killed with its group on time-out)."""
        proc = subprocess.Popen(argv, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True,
                                cwd=ROOT)
        self.started.append(proc)  # type: ignore[arg-type]
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill_group(proc, signal.SIGKILL)
            out, err = proc.communicate()
            raise AssertionError(f"{argv} did not finish in {timeout} s\n{out}\n{err}")
        return subprocess.CompletedProcess(argv, proc.returncode, out, err)

    def stop_all(self) -> None:
        for proc in self.started:
            kill_group(proc, signal.SIGTERM)
        deadline = time.monotonic() + 5.0
        for proc in self.started:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            kill_group(proc, signal.SIGKILL)
            proc.wait()


def kill_group(proc: subprocess.Popen[bytes], sig: int) -> None:
    """Signal the process group of ``proc`` (gone already: nothing)."""
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass
