"""Shared fixtures: loopback-only isolation, one ROS domain per test, process clean-up."""

from __future__ import annotations

import fcntl
import importlib
import itertools
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType

import pytest

from colcos_runtime import dds
from support import BIN, ROOT, Processes

# In-test participants (tests/rosprobe.py) and child scripts run with the colcos Fast DDS
# profile, as every colcos process does (colcos_runtime.rosmain.init).
dds.use_profile()

SHM = Path("/dev/shm")
# Domain ids 1..100 (valid for Fast DDS on one host); one per test, in order.
_DOMAINS = itertools.cycle(range(1, 101))


@pytest.fixture(scope="module")
def bench_module() -> Iterator[Callable[[str], ModuleType]]:
    """Imports a module of bench/ (e.g. ``bench_module("baseline")``) for one test module."""
    bench = str(ROOT / "bench")
    sys.path.insert(0, bench)
    try:
        yield importlib.import_module
    finally:
        sys.path.remove(bench)


def loopback_only() -> bool:
    """True inside a network namespace whose only interface is an up loopback."""
    # /proc/net/dev is per network namespace (/sys/class/net shows the mount's namespace).
    lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    interfaces = sorted(line.split(":")[0].strip() for line in lines)
    if interfaces != ["lo"]:
        return False
    link = subprocess.run(["ip", "-o", "link", "show", "lo"], capture_output=True, text=True)
    return ",UP" in link.stdout


def _shm_files() -> set[str]:
    return {p.name for p in SHM.glob("*fastrtps_*")} if SHM.is_dir() else set()


def _lock_is_free(lock: Path) -> bool:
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
        if _lock_is_free(SHM / f"{name}_el"):
            for stale in (name, f"{name}_el", f"sem.{name}_mutex"):
                (SHM / stale).unlink(missing_ok=True)


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for ROS processes: loopback-only, a domain of this test's own."""
    if not loopback_only():
        pytest.fail("ROS tests must run in a loopback-only network namespace: use ./test.sh "
                    "(or: unshare -n sh -c 'ip link set lo up && pytest')")
    env = dict(os.environ)
    env.update({
        "ROS_DOMAIN_ID": str(next(_DOMAINS)),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        # Has no effect in the LOCALHOST range, where rmw_fastrtps installs its own shared
        # memory + UDP transports (measured: 5 MB of messages, 0.3 MB over loopback); kept
        # for the SUBNET control of test_ros_reliability. What keeps other test runs' shared
        # memory away is test.sh's private /dev/shm.
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
        "PYTHONUNBUFFERED": "1",
        "RCUTILS_CONSOLE_OUTPUT_FORMAT": "[{severity}] [{name}]: {message}",
        "PATH": f"{BIN}:{env.get('PATH', '')}",
    })
    return env


@pytest.fixture
def procs(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Processes]:
    """Start processes for a test; stops them all and cleans their shared memory after."""
    before = _shm_files()
    logs = tmp_path / "proc-logs"
    logs.mkdir()
    processes = Processes(ros_env, logs)
    try:
        yield processes
    finally:
        processes.stop_all()
        clean_stale_shm(_shm_files() - before)
