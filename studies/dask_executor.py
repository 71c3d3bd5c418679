"""The Dask executor: chunks of runs on a Dask cluster, each in a child process of its worker.

A run that kills its process kills that child, never the Dask worker: the worker finds the
culprit by re-running the chunk one run at a time and returns the same records as the process
executor (see :mod:`optframe.studies.runner`).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from .execute import Chunker, crash_record, execute_chunk, execute_run
from .record import Records, RunRecord
from .tasks import RunnerError, RunTask, TaskQueue
from .workers import _CRASHED, WINDOW_PER_WORKER, _init_worker, _mp_context, process_identity


def run_dask(
    tasks: Iterable[RunTask], workers: int, plugins: Sequence[str] = (), address: str | None = None, **_: Any
) -> Records:
    """Dask distributed: the cluster at ``address``, or a local one on loopback.

    Each chunk runs in a child process of its Dask worker (:func:`execute_chunk_isolated`); the
    local cluster's workers are started non-daemonic so that they may have one. A remote
    cluster whose workers are daemonic runs chunks in the worker itself: a run that kills its
    worker is then found by Dask's retries and a re-run alone.
    """
    import dask

    # read by the nanny at every worker (re)start, so it holds for the whole run
    with dask.config.set({"distributed.worker.daemon": False}):
        yield from _run_dask(import_distributed(), TaskQueue.of(tasks), workers, address)


def _run_dask(distributed: Any, queue: TaskQueue, workers: int, address: str | None) -> Records:
    import logging

    cluster = None
    try:
        if address:
            client = distributed.Client(address, timeout="30s")
        else:
            cluster = distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(cluster)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise RunnerError(f"cannot connect to the Dask scheduler {address or '(local cluster)'}: {exc}") from None
    try:
        # a remote cluster's size is its own, not this machine's core count
        slots = sum(client.nthreads().values()) if address else workers
        suspects: list[RunTask] = []
        yield from _drain_dask(client, distributed.as_completed, queue, max(1, slots) * WINDOW_PER_WORKER, suspects)
        for task in suspects:  # each alone, nothing else in flight: a crash names its culprit
            yield _dask_alone(client, task)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _dask_alone(client: Any, task: RunTask) -> RunRecord:
    from distributed import KilledWorker

    fut = client.submit(execute_chunk_isolated, [task], pure=False)
    try:
        records: list[RunRecord] = fut.result()
        return records[0]
    except KilledWorker:
        return crash_record(task, "WorkerCrashed", _CRASHED)  # the same record as the process executor's
    finally:
        fut.release()


# A Dask worker's child process (one per worker process, made on first use, replaced after a crash).
_child: dict[str, ProcessPoolExecutor] = {}


def execute_chunk_isolated(tasks: Sequence[RunTask]) -> list[RunRecord]:
    """Run a chunk in a child process of this (Dask worker) process; a run that kills the child
    is found by re-running the chunk's runs one at a time, and recorded as ``WorkerCrashed``.
    In a daemonic worker, which may not have children, the chunk runs here instead.
    """
    try:
        return _child_pool(tasks).submit(execute_chunk, tasks).result()
    except _NoChildren:
        return execute_chunk(tasks)
    except BrokenProcessPool:
        _drop_child()
    records = []
    for task in tasks:
        try:
            records.append(_child_pool(tasks).submit(execute_run, task).result())
        except BrokenProcessPool:
            _drop_child()
            records.append(crash_record(task, "WorkerCrashed", _CRASHED))
    return records


class _NoChildren(Exception):
    pass


def _child_pool(tasks: Sequence[RunTask]) -> ProcessPoolExecutor:
    pool = _child.get("pool")
    if pool is None:
        if multiprocessing.current_process().daemon:
            raise _NoChildren
        ctx = _mp_context()
        me = os.getpid()
        plugins = tuple(dict.fromkeys(p for t in tasks for p in t.plugins))
        pool = _child["pool"] = ProcessPoolExecutor(
            1, mp_context=ctx, initializer=_init_worker, initargs=(plugins, ctx.Event(), (me, process_identity(me)))
        )
    return pool


def _drop_child() -> None:
    pool = _child.pop("pool", None)
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


def import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise RunnerError("the dask executor needs dask.distributed: pip install 'optframe[dask]'") from None
    return distributed


def _drain_dask(client: Any, as_completed: Any, queue: TaskQueue, window: int, suspects: list[RunTask]) -> Records:
    """Keep ``window`` chunks in flight; a chunk whose worker died goes to ``suspects``."""
    from distributed import KilledWorker

    inflight: dict[str, list[RunTask]] = {}
    chunker = Chunker()
    ac = as_completed()

    def submit_more() -> None:
        while queue and len(inflight) < window:
            chunk = chunker.take(queue)
            fut = client.submit(execute_chunk_isolated, chunk, pure=False)
            inflight[fut.key] = chunk
            ac.add(fut)

    submit_more()
    for fut in ac:
        chunk = inflight.pop(fut.key)
        try:
            records = fut.result()
        except KilledWorker:
            records = []
            suspects.extend(chunk)
        fut.release()
        for rec in records:
            chunker.seen(rec)
            yield rec
        submit_more()
