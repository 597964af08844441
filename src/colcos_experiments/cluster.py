"""Sweep batches on a Dask distributed cluster: an existing scheduler or a local one.

``--cluster tcp://HOST:PORT`` connects to a running ``dask scheduler``;
``--cluster local:W`` starts a ``LocalCluster`` of W single-threaded worker processes, every
server of it bound to 127.0.0.1 on a free port, closed when the sweep ends. A task is one
call of a function on one batch; a worker lost mid-batch costs that batch only, which the
scheduler runs again elsewhere.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from colcos_experiments.errors import SweepError

T = TypeVar("T")
R = TypeVar("R")

LOCAL_HOST = "127.0.0.1"
CONNECT_TIMEOUT_S = 30
_ADDRESS = re.compile(r"(tcp|tls)://[^\s:/]+:\d{1,5}")
_LOCAL = re.compile(r"local:(\d+)")


@dataclass(frozen=True)
class ClusterSpec:
    """A parsed ``--cluster`` value: an address to connect to, or local workers to start."""

    address: str | None = None
    local_workers: int = 0

    def describe(self) -> str:
        if self.address is not None:
            return f"Dask scheduler {self.address}"
        return f"local Dask cluster of {self.local_workers} workers on {LOCAL_HOST}"


def parse(value: str) -> ClusterSpec:
    """``tcp://HOST:PORT`` (also ``tls://``) or ``local:W`` with W >= 1."""
    if _ADDRESS.fullmatch(value):
        return ClusterSpec(address=value)
    local = _LOCAL.fullmatch(value)
    if local:
        workers = int(local.group(1))
        if workers < 1:
            raise SweepError(f"--cluster {value!r}: expected local:W with W >= 1 workers")
        return ClusterSpec(local_workers=workers)
    raise SweepError(f"--cluster {value!r}: expected tcp://HOST:PORT (a running Dask "
                     "scheduler) or local:W (W local worker processes)")


@contextlib.contextmanager
def client(spec: ClusterSpec) -> Iterator[Any]:
    """A ``distributed.Client`` for ``spec``; a local cluster lives as long as the context."""
    import distributed  # the lab's dependency only: no node imports it

    if spec.address is not None:
        try:
            c = distributed.Client(spec.address, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as err:
            raise SweepError(f"--cluster {spec.address}: no Dask scheduler answered within "
                             f"{CONNECT_TIMEOUT_S} s ({err})") from err
        with c:
            yield c
        return
    with distributed.LocalCluster(n_workers=spec.local_workers, threads_per_worker=1,
                                  processes=True, host=LOCAL_HOST, scheduler_port=0,
                                  dashboard_address=f"{LOCAL_HOST}:0") as cluster, \
            distributed.Client(cluster) as c:
        yield c


def map_unordered(c: Any, fn: Callable[..., R], tasks: Sequence[tuple[Any, ...]]
                  ) -> Iterator[tuple[int, R]]:
    """``(index, fn(*tasks[index]))`` as each task finishes; an interruption cancels the
    tasks still pending."""
    import distributed

    futures = [c.submit(fn, *args, pure=False) for args in tasks]
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        for future in distributed.as_completed(futures):
            try:
                result = future.result()
            except ModuleNotFoundError as err:
                raise SweepError(f"a Dask worker cannot import {err.name!r}: every worker "
                                 "needs colcos installed, the same version as here "
                                 "(docs/cluster.md)") from err
            except distributed.KilledWorker as err:
                raise SweepError(f"a batch of trials was on every worker that died ({err}); "
                                 "see the workers' logs (memory?)") from err
            yield index[future.key], result
    finally:
        c.cancel([f for f in futures if not f.done()])
