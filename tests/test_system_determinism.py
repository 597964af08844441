"""The same seed gives the same result.json, run after run, on a machine under load."""

from __future__ import annotations

import subprocess
import sys

from colcos_arena import result
from test_system_deployment import QUICK_WORLD, deploy, write_world

BUSY = "import time\nend = time.monotonic() + 600\nwhile time.monotonic() < end: pass\n"


def test_same_seed_gives_identical_results_five_times_while_both_cores_are_busy(procs,
                                                                               tmp_path):
    world = write_world(tmp_path, {**QUICK_WORLD, "trial": {"t_out_s": 20.0, "seed": 5}})
    hogs = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(2)]
    try:
        records = []
        for k in range(5):
            assert all(h.poll() is None for h in hogs), "the load must last all five runs"
            _, record = deploy(procs, tmp_path / f"run{k}", "--config", str(world), "--no-plot")
            records.append(result.reproducible_part(record))
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert records[0]["success"] is True
    for k in range(1, 5):
        assert records[k] == records[0], f"run {k} differs from run 0"
    trajectories = {(tmp_path / f"run{k}" / "trajectory.csv").read_text() for k in range(5)}
    assert len(trajectories) == 1  # every step of every robot, not only the end
