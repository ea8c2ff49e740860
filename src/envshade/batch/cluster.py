"""The Dask client of a batch: the caller's, one on a scheduler address, or a LocalCluster.

The local cluster is worker *processes* (one thread each, so NumPy's work is not serialised by
the GIL and a crashing item takes one process down), on 127.0.0.1, without the dashboard.
``distributed.scheduler.allowed-failures`` is set to :data:`ALLOWED_FAILURES` there: an item
whose worker dies is run again on another worker, up to that many times, and then reported
failed (a map that crashes or exhausts the memory of every worker it meets). On a scheduler of
your own, its configuration decides (see docs/scale-out.md for the worker settings).
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from typing import Any

from ..checks import as_float, as_int
from ..errors import EnvshadeError
from ..threads import cpus

__all__ = ["ALLOWED_FAILURES", "LOCAL_SETTINGS", "batch_client", "local_cluster"]

#: Worker deaths an item of a local batch survives (then it is reported failed).
ALLOWED_FAILURES = 2

#: The Dask configuration of the local cluster (set in this process before it starts; the
#: nannies pass it to the worker processes). docs/scale-out.md gives the same as YAML for a
#: cluster of your own; bench/batch.py measures the cluster's own CPU with and without it.
LOCAL_SETTINGS: dict[str, object] = {
    "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
    # Dask sets MALLOC_TRIM_THRESHOLD_=65536 in its workers; any value turns off glibc's
    # dynamic mmap threshold, so that every large NumPy temporary is a fresh mmap and its
    # page faults: a bake ran 2.5-4x slower in a worker than in a plain process.
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    # one thread per item (envshade.threads): the batch's parallelism is one item per worker
    "distributed.nanny.pre-spawn-environ.ENVSHADE_THREADS": "1",
    # The cluster's own CPU while items run (one item takes seconds): by default each worker
    # samples its running thread's stack every 10 ms for the dashboard's profile, every
    # server checks its event loop every 20 ms and samples the system and the disks every
    # 500 ms, and each worker and nanny reads its memory every 100 ms. Here: no profile (no
    # dashboard to show it), ticks every 500 ms, the system every 5 s without the disks,
    # memory every second (envshade's own budget refuses an oversized map before it starts).
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    # the active memory manager has no replicas to drop (each task returns a small record);
    # work stealing stays on: it costs nothing measurable (bench/README.md) and moves an
    # item queued behind a long one (maps of mixed sizes) to a free worker
    "distributed.scheduler.active-memory-manager.start": False,
}


def local_cluster(n_workers: int, settings: dict[str, object] | None = None) -> Any:
    """A new ``LocalCluster`` of ``n_workers`` processes of one thread on 127.0.0.1, without
    the dashboard, configured with ``settings`` (default :data:`LOCAL_SETTINGS`)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(LOCAL_SETTINGS if settings is None else settings):
        return LocalCluster(
            n_workers=n_workers,
            processes=True,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            # no dashboard; the scheduler's health/metrics HTTP server on a free loopback port
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )


@contextlib.contextmanager
def batch_client(
    client: Any = None,
    workers: int | None = None,
    scheduler: str | None = None,
    connect_timeout: float = 10.0,
) -> Iterator[Any]:
    """Yield a ``dask.distributed.Client``: ``client`` itself (left open), or one made here on
    ``scheduler`` or on a new LocalCluster of ``workers`` processes (closed after)."""
    if client is not None:
        if workers is not None or scheduler is not None:
            raise EnvshadeError("give a client, or workers / a scheduler address, not both")
        yield client
        return
    if workers is not None and scheduler is not None:
        raise EnvshadeError("--workers and --scheduler exclude each other (a cluster has its own)")
    timeout = as_float("--connect-timeout", connect_timeout, lo=0.0, lo_open=True, hi=3600.0)
    from distributed import Client

    if scheduler is not None:
        try:
            c = Client(scheduler, timeout=timeout, set_as_default=False)
        except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError (address)
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise EnvshadeError(
                f"--scheduler {scheduler}: no Dask scheduler answered within {timeout:g} s "
                f"({reason[:160]})"
            ) from None
        with contextlib.closing(c):
            yield c
        return
    n = cpus() if workers is None else as_int("--workers", workers, lo=1, hi=1024)
    cluster = local_cluster(n)
    with contextlib.closing(cluster), Client(cluster, set_as_default=False) as c:
        yield c
