"""colcos-sweep on a Dask cluster: the same rows as local workers, a killed worker costs only
its batch, and nothing of a local cluster listens beyond loopback."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import distributed
import pytest

from colcos_experiments import cli, cluster, sweep
from colcos_experiments.errors import SweepError
from colcos_experiments.experiments import Point, custom_points
from colcos_interfaces_py import world as world_config
from sockets import listening

SEED = 606  # no other test sweeps at this seed


SPEC = """\
name: small
base: {robots.count: 2, trial.t_out_s: 20}
grid: {repellent.enabled: [true, false]}
"""


@pytest.fixture
def spec(tmp_path: Path) -> Path:
    """Two worlds of two robots and short trials (the engine's cost is not under test)."""
    path = tmp_path / "small.yaml"
    path.write_text(SPEC, encoding="utf-8")
    return path


@pytest.fixture
def points(spec: Path) -> list[Point]:
    return custom_points(spec, world_config.load(None))


@pytest.mark.parametrize("value, expected", [
    ("tcp://127.0.0.1:8786", cluster.ClusterSpec(address="tcp://127.0.0.1:8786")),
    ("tls://scheduler.lab:8786", cluster.ClusterSpec(address="tls://scheduler.lab:8786")),
    ("local:1", cluster.ClusterSpec(local_workers=1)),
    ("local:12", cluster.ClusterSpec(local_workers=12)),
])
def test_cluster_values_parse(value: str, expected: cluster.ClusterSpec) -> None:
    assert cluster.parse(value) == expected


@pytest.mark.parametrize("value, expected", [
    ("local:0", "--cluster 'local:0': expected local:W with W >= 1 workers"),
    ("local", "--cluster 'local': expected tcp://HOST:PORT (a running Dask scheduler) or "
              "local:W (W local worker processes)"),
    ("127.0.0.1:8786", "--cluster '127.0.0.1:8786': expected tcp://HOST:PORT (a running Dask "
                       "scheduler) or local:W (W local worker processes)"),
    ("tcp://host", "--cluster 'tcp://host': expected tcp://HOST:PORT (a running Dask "
                   "scheduler) or local:W (W local worker processes)"),
])
def test_bad_cluster_values_are_refused_by_name(value: str, expected: str) -> None:
    with pytest.raises(SweepError) as err:
        cluster.parse(value)
    assert str(err.value) == expected


def test_the_ros_engine_refuses_a_cluster() -> None:
    with pytest.raises(SweepError, match=r"^--cluster local:2: runs the batch engine only"):
        sweep.cluster_spec("local:2", "ros")
    assert sweep.cluster_spec(None, "ros") is None


def test_a_local_cluster_listens_only_on_loopback() -> None:
    with cluster.client(cluster.parse("local:2")) as c:
        assert len(c.scheduler_info()["workers"]) == 2
        found = listening(os.getpid())
    # scheduler, its HTTP server, and per worker its nanny, itself and its HTTP server
    assert len(found) >= 7
    assert {host for host, _ in found} == {"127.0.0.1"}


def test_a_local_cluster_gives_the_rows_of_local_workers(
        points: list[Point], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep, "CHUNK", 2)  # several batches per world
    local = sweep.run_points(points, 5, SEED, 1, "batch", tmp_path)
    seen: list[int] = []
    dask = sweep.run_points(points, 5, SEED, 1, "batch", tmp_path, progress=seen.append,
                            cluster="local:2")
    assert dask == local
    assert len(dask) == 10
    assert sorted(seen) == [1, 1, 2, 2, 2, 2]  # per world batches of 2, 2 and 1 trials


def test_a_killed_worker_costs_only_its_batch(points: list[Point], tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep, "CHUNK", 1)
    expected = sweep.run_points(points, 6, SEED, 1, "batch", tmp_path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  scheduler_port=0, dashboard_address="127.0.0.1:0") as lc, \
            distributed.Client(lc) as c:
        killed: list[int] = []

        def kill_a_busy_worker(n: int) -> None:
            if killed:
                return
            busy = [w for w, keys in c.processing().items() if keys]
            assert busy, "no worker had a batch in hand"
            pid = c.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

        rows = sweep.run_points(points, 6, SEED, 1, "batch", tmp_path,
                                progress=kill_a_busy_worker, cluster=lc.scheduler_address)
        alive = set(c.run(os.getpid).values())
    assert rows == expected
    assert len(killed) == 1 and killed[0] not in alive


def test_an_absent_scheduler_is_named(points: list[Point], tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1)
    with pytest.raises(SweepError, match=r"^--cluster tcp://127\.0\.0\.1:9: no Dask scheduler "
                                         r"answered within 1 s"):
        sweep.run_points(points, 1, SEED, 1, "batch", tmp_path, cluster="tcp://127.0.0.1:9")


def test_the_cli_on_a_local_cluster_writes_and_resumes_the_file_of_local_workers(
        spec: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    common = ["custom", "--spec", str(spec), "--trials", "3", "--seed", str(SEED),
              "--no-figures"]
    assert cli.main([*common, "--workers", "1", "--out", str(tmp_path / "local")]) == 0
    assert cli.main([*common, "--cluster", "local:2", "--out", str(tmp_path / "dask")]) == 0
    err = capsys.readouterr().err
    assert f"batch engine, local Dask cluster of 2 workers on 127.0.0.1 -> {tmp_path / 'dask'}" \
        in err
    expected = (tmp_path / "local" / "trials.csv").read_bytes()
    assert (tmp_path / "dask" / "trials.csv").read_bytes() == expected
    # an interrupted sweep (header and two trials kept) resumed on a cluster
    kept = expected.decode().splitlines(keepends=True)[:3]
    (tmp_path / "dask" / "trials.csv").write_text("".join(kept), encoding="utf-8")
    assert cli.main(["--resume", str(tmp_path / "dask"), "--cluster", "local:2",
                     "--no-figures"]) == 0
    assert "(resumed: 2 trials done)" in capsys.readouterr().err
    assert (tmp_path / "dask" / "trials.csv").read_bytes() == expected


@pytest.mark.parametrize("argv, message", [
    (["ablation", "--cluster", "local:0"],
     "colcos-sweep: --cluster 'local:0': expected local:W with W >= 1 workers\n"),
    (["ablation", "--engine", "ros", "--cluster", "local:2"],
     "colcos-sweep: --cluster local:2: runs the batch engine only; the ros engine deploys "
     "every trial on this machine (give --workers, or --engine batch)\n"),
])
def test_the_cli_refuses_a_bad_cluster_before_it_writes_anything(
        argv: list[str], message: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([*argv, "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == message
    assert not (tmp_path / "out").exists()
