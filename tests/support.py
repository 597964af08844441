"""What tests share besides fixtures: the project's paths and the processes a test starts.

Tests import these from here (``from support import BIN``); conftest.py holds the fixtures.
"""

from __future__ import annotations

import contextlib
import fcntl
import itertools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SHM = Path("/dev/shm")
# Domain ids 1..100 (valid for Fast DDS on one host); one per test, in order.
DOMAINS = itertools.cycle(range(1, 101))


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


def loopback_only() -> bool:
    """True inside a network namespace whose only interface is an up loopback."""
    # /proc/net/dev is per network namespace (/sys/class/net shows the mount's namespace).
    lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    interfaces = sorted(line.split(":")[0].strip() for line in lines)
    if interfaces != ["lo"]:
        return False
    link = subprocess.run(["ip", "-o", "link", "show", "lo"], capture_output=True, text=True)
    return ",UP" in link.stdout


def shm_files() -> set[str]:
    """Names of the Fast DDS shared-memory files in /dev/shm."""
    return {p.name for p in SHM.glob("*fastrtps_*")} if SHM.is_dir() else set()


def lock_is_free(lock: Path) -> bool:
    """True when no live process holds the Fast DDS file lock ``lock`` (or it is gone)."""
    try:
        fd = os.open(lock, os.O_RDWR)
    except OSError:
        return True
    try:
        fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def clean_stale_shm(names: set[str]) -> None:
    """Remove the Fast DDS segments among ``names`` that no live process uses any more.

    A segment ``fastrtps_X`` is in use while its lock file ``fastrtps_X_el`` is locked; port
    segments of finished participants stay behind without a lock file.
    """
    for name in sorted(n for n in names if n.startswith("fastrtps_") and not n.endswith("_el")):
        if lock_is_free(SHM / f"{name}_el"):
            for stale in (name, f"{name}_el", f"sem.{name}_mutex"):
                (SHM / stale).unlink(missing_ok=True)


@contextlib.contextmanager
def cpu_hogs(count: int | None = None) -> Iterator[list[subprocess.Popen[bytes]]]:
    """``count`` busy loops (default: one per core) for the duration of the block."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"],
                             start_new_session=True)
            for _ in range((os.cpu_count() or 1) if count is None else count)]
    try:
        yield hogs
    finally:
        for hog in hogs:
            kill_group(hog, signal.SIGKILL)
            hog.wait()
