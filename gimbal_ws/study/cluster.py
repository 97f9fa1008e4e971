"""The Dask client of a study or a tuning: a local cluster of worker processes (started from a fork
server that has the engine loaded), optionally with one worker in this process, or an existing
cluster at a scheduler's address."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from typing import Any

from gimbal_ws.common.errors import UserError
from gimbal_ws.common.startup import environment

WORKER_PRELOAD = ("distributed", "gimbal_ws.study.worker_start")
HERE = "here"  # the name of the local cluster's worker in this process (dask_client(here=True))

# The local cluster's own bookkeeping, made rarer: every server (the scheduler and this process's
# worker and nanny share one event loop with the worker thread here) samples its worker thread's
# stack every 10 ms for a profile, wakes every 20 ms to time its loop and every 0.5 s reads psutil's
# process, disk and network counters, all for a dashboard the study does not start. In a 2-worker
# study they were most of the CPU of both processes' event loops (bench/README.md), and each of
# their wake-ups takes the GIL from this process's worker thread.
# The memory monitors (a worker paused or restarted near its limit) keep their period.
QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",  # a blocked loop is still reported (after 3 s)
    "distributed.admin.system-monitor.interval": "5s",
}


def local_workers(workers: int | None, scheduler: str | None) -> int:
    """Workers of a study run here: ``workers``, by default one per core (0 at a scheduler)."""
    if workers is not None and workers < 1:
        raise UserError("--workers must be at least 1")
    if scheduler is not None:
        return 0
    return workers if workers is not None else (os.cpu_count() or 1)


def start_workers(workers: int | None, scheduler: str | None) -> None:
    """Start what the local cluster's worker processes are forked from now, if a study with these
    options has any: its imports then run beside the command's own, the study's loading included
    (this module imports nothing heavy, so a command can call it first)."""
    if local_workers(workers, scheduler) > 1:
        start_fork_server()


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None, here: bool = False) -> Iterator[Any]:
    """A ``distributed.Client`` on a local cluster of ``workers`` single-threaded workers, or
    connected to ``scheduler``; the cluster (if local) lives as long as the context.

    ``here``: one of the local workers is a thread of this process, which takes tasks as soon as
    the scheduler is up, and the others are processes that join as they start (the context does not
    wait for them): on a machine of ``workers`` cores, this process is then one of the cores' worker
    rather than a client competing with them, and runs start a fork server's imports earlier."""
    if scheduler is None:
        start_fork_server()  # its imports overlap this process's import of Dask
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - distributed is in the lock file
        raise UserError(f"Dask distributed is not importable ({exc}); use --workers 1") from None
    import dask

    with contextlib.ExitStack() as scope:
        if scheduler is None:
            # for the cluster's life (a worker the nanny restarts is started the same way)
            method = {"distributed.worker.multiprocessing-method": start_method()}
            scope.enter_context(dask.config.set({**method, **QUIET}))  # the nanny passes it on
            # no dashboard; the scheduler's HTTP routes (health) on a free local port: on 8787,
            # when taken (another study, any Dask), Dask warns on the command's stderr
            cluster = LocalCluster(
                n_workers=0 if here else workers, threads_per_worker=1, processes=True,
                dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                silence_logs=40, memory_limit=_memory_limit(workers),
            )  # fmt: skip
            scope.callback(_close_quietly, cluster)
            # a Client of a cluster waits for the cluster's workers to start: made before they are
            # added, it does not wait for the worker processes
            client = Client(cluster)
            if here:
                _add_workers(cluster, workers)
        else:
            try:
                client = Client(scheduler, timeout=20)
            except (OSError, TimeoutError) as exc:
                raise UserError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        with client:
            yield client


def _close_quietly(cluster: Any) -> None:
    """Close the local cluster without its teardown's noise on the command's stderr: a worker
    thread of this process whose heartbeat is in flight as the scheduler closes logs the closed
    stream as an ERROR with its traceback (seen under load after every run was done). Errors while
    the study runs are still shown; only those of the close are dropped."""
    import logging

    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        cluster.close(timeout=30)
    finally:
        logger.setLevel(level)


def _memory_limit(workers: int) -> int:
    """Each worker process's share of the machine's memory (LocalCluster's own default)."""
    import logging

    from distributed.worker_memory import parse_memory_limit

    return parse_memory_limit("auto", 1, workers, logger=logging.getLogger("distributed.worker"))


def _add_workers(cluster: Any, workers: int) -> None:
    """A worker thread in this process and ``workers - 1`` worker processes, started without
    waiting (``SpecCluster.scale`` starts them on the cluster's event loop); the first process
    holds the ``OFFLOAD`` resource."""
    from distributed import Worker

    if workers > 1:
        ((name, spec),) = cluster.new_worker_spec().items()
        resources = {**(spec["options"].get("resources") or {}), OFFLOAD: 1}
        cluster.worker_spec[name] = {**spec, "options": {**spec["options"], "resources": resources}}
    options = {k: v for k, v in cluster.new_spec["options"].items() if k != "memory_limit"}
    # no memory limit of its own: this process's memory is the command's, not a worker's to pause
    cluster.worker_spec[HERE] = {"cls": Worker, "options": {**options, "memory_limit": 0}}
    cluster.scale(workers)


OFFLOAD = "gimbal_ws_offload"  # the resource of the local cluster's worker process that takes offloads


def elsewhere(client: Any, local: bool) -> Callable[..., Callable[[], Any]]:
    """``offload(fn, *args)``: ``fn(*args)`` on one worker of ``client``'s cluster other than this
    process's own (which is left to this process's work), the same worker for every call, so what
    one call loads (e.g. matplotlib) serves the next; call its result for fn's result.

    ``local``: a cluster of ``dask_client(here=True)``, whose first worker process takes them (a
    call made before that process joined is queued for it; its result is computed here if the
    process has still not joined when it is asked for); otherwise the first other worker connected
    now, or this process if there is none."""
    if local:
        where: dict[str, Any] | None = {"resources": {OFFLOAD: 1}}
    else:
        others = [a for a, w in client.scheduler_info()["workers"].items() if w.get("name") != HERE]
        where = {"workers": others[:1], "allow_other_workers": False} if others else None

    def offload(fn: Callable[..., Any], *args: Any) -> Callable[[], Any]:
        if where is None:
            return lambda: fn(*args)
        future = client.submit(fn, *args, pure=False, priority=1, **where)

        def result() -> Any:
            if local and not _joined(client):  # every run was done here: so is this
                future.cancel()
                return fn(*args)
            return future.result()

        return result

    return offload


def _joined(client: Any) -> bool:
    """Whether the local cluster's worker process that takes offloads has joined."""
    return any(OFFLOAD in (w.get("resources") or {}) for w in client.scheduler_info()["workers"].values())


def start_method() -> str:
    """How the local cluster starts its workers: forked from multiprocessing's fork server, which
    imports ``WORKER_PRELOAD`` once (each worker starts with the engine and the compiled loop
    loaded); spawned (each imports them itself) where there is no fork server."""
    import multiprocessing

    import dask
    from distributed import utils

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    if hasattr(utils, "_forkserver_preload_set"):
        # Dask sets its own preload list once, at its first forkserver context, importing each
        # package of it here first (pandas among them: half a second before the cluster starts);
        # ours is the list, so Dask's is marked as set
        utils._forkserver_preload_set = True
    else:
        with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
            utils.get_mp_context()  # Dask's list, set before ours
    # ours; it applies when the server starts (the first worker of this process)
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_PRELOAD))
    return "forkserver"


def start_fork_server() -> None:
    """Start the fork server of the local cluster's workers now, with ``WORKER_PRELOAD``: it
    imports them (about 2 s) in a process of its own while this one imports Dask and starts the
    scheduler, instead of after them. A running server keeps its preload (Dask's own list, set
    later by ``start_method``, does not replace it)."""
    import multiprocessing
    from multiprocessing import forkserver

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_PRELOAD))
    # The server is ``python -c ...``, whose import path starts with the working directory (this
    # Python's fork server does not take the command's): a gimbal_ws there would be imported in
    # the workers in place of the installed one. Started with PYTHONSAFEPATH, it has none.
    with environment("PYTHONSAFEPATH", "1"):
        forkserver.ensure_running()
