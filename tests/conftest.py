"""Shared fixtures: loopback-only isolation, one ROS domain per test, process clean-up."""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType

import pytest

from colcos_runtime import dds
from support import BIN, DOMAINS, ROOT, Processes, clean_stale_shm, loopback_only, shm_files

# In-test participants (tests/rosprobe.py) and child scripts run with the colcos Fast DDS
# profile, as every colcos process does (colcos_runtime.rosmain.init).
dds.use_profile()



@pytest.fixture(scope="module")
def bench_module() -> Iterator[Callable[[str], ModuleType]]:
    """Imports a module of bench/ (e.g. ``bench_module("baseline")``) for one test module."""
    bench = str(ROOT / "bench")
    sys.path.insert(0, bench)
    try:
        yield importlib.import_module
    finally:
        sys.path.remove(bench)


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for ROS processes: loopback-only, a domain of this test's own."""
    if not loopback_only():
        pytest.fail("ROS tests must run in a loopback-only network namespace: use ./test.sh "
                    "(or: unshare -n sh -c 'ip link set lo up && pytest')")
    env = dict(os.environ)
    env.update({
        "ROS_DOMAIN_ID": str(next(DOMAINS)),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        # Has no effect in the LOCALHOST range, where rmw_fastrtps installs its own shared
        # memory + UDP transports (measured: 5 MB of messages, 0.3 MB over loopback); kept
        # for the SUBNET control of test_system_reliability. What keeps other test runs' shared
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
    before = shm_files()
    logs = tmp_path / "proc-logs"
    logs.mkdir()
    processes = Processes(ros_env, logs)
    try:
        yield processes
    finally:
        processes.stop_all()
        clean_stale_shm(shm_files() - before)
