"""The serial and the local-process executors, and the watchdog that ends workers with their runner.

A run that kills its worker process is found by re-running the runs that were in flight one at a
time, and stored as a ``WorkerCrashed`` error (see :mod:`optframe.studies.runner`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import threadpoolctl

from .execute import Chunker, crash_record, execute_chunk, execute_run
from .plugins import load_plugins
from .record import Records, RunRecord
from .tasks import RunnerError, RunTask, TaskQueue

WINDOW_PER_WORKER = 4  # chunks in flight per worker: enough to hide latency, bounded memory


def run_serial(tasks: Iterable[RunTask], **_: Any) -> Records:
    for task in tasks:
        yield execute_run(task)


def _mp_context() -> multiprocessing.context.BaseContext:
    # forkserver forks workers from a clean server that has imported optframe once (fast start,
    # no inherited threads or locks); spawn where forkserver does not exist.
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["optframe.studies._preload"])
        return ctx
    return multiprocessing.get_context("spawn")


def _init_worker(plugins: tuple[str, ...], started: Any, runner: tuple[int, str | None]) -> None:
    die_with(*runner)
    one_blas_thread()
    load_plugins(plugins)
    started.set()


def one_blas_thread() -> None:
    """Limit this process's BLAS and OpenMP pools to one thread, as Dask's nanny does for its
    workers (``distributed.nanny.pre-spawn-environ``): the workers are the parallelism, and a pool
    per worker oversubscribes the cores. Measured: scipy's L-BFGS-B on a 10-D function took 10 times
    as long with OpenBLAS's default pool while two other processes kept both cores busy.
    """
    threadpoolctl.threadpool_limits(limits=1)


_WATCH_SECONDS = 0.2  # how often a worker looks for its runner


def process_identity(pid: int) -> str | None:
    """The start time of process ``pid`` (from /proc), which tells it from a later process that
    reuses the number; None where /proc is not available.
    """
    fields = _proc_stat(pid)
    return None if fields is None else fields[19].decode()


def _proc_stat(pid: int) -> list[bytes] | None:
    """The fields of /proc/<pid>/stat after the command name (state first), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rsplit(b")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _alive(pid: int, identity: str | None) -> bool:
    if identity is not None:  # /proc: a zombie (killed, not yet reaped) or a reused number is dead
        fields = _proc_stat(pid)
        return fields is not None and fields[0] not in (b"Z", b"X") and fields[19].decode() == identity
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def die_with(pid: int, identity: str | None) -> None:
    """Make this (worker) process end when process ``pid`` (the runner) ends.

    A forkserver worker's parent is the forkserver, which itself ends when the runner does; the
    parent-death signal (Linux ``prctl(PR_SET_PDEATHSIG)``) kills the worker then. The watchdog
    thread covers every other case (spawned workers, other systems, a forkserver kept alive).
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - the watchdog still runs
            pass

    def watch() -> None:
        while _alive(pid, identity):
            time.sleep(_WATCH_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="optframe-runner-watchdog", daemon=True).start()


def _terminate(executor: ProcessPoolExecutor) -> None:
    """End the pool's workers now (the runner is stopping: their runs would be lost anyway)."""
    for proc in list((getattr(executor, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.terminate()


def run_processes(tasks: Iterable[RunTask], workers: int, plugins: Sequence[str] = (), **_: Any) -> Records:
    """Local worker processes; a run that kills its worker is re-run alone and recorded as an error."""
    ctx = _mp_context()
    started = ctx.Event()  # set by the first worker that starts: tells a crash from a failed start
    me = os.getpid()
    runner = (me, process_identity(me))

    def pool(size: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            size, mp_context=ctx, initializer=_init_worker, initargs=(tuple(plugins), started, runner)
        )

    queue = TaskQueue.of(tasks)
    suspects: list[RunTask] = []
    while queue:
        executor = pool(max(1, min(workers, len(queue))))
        with _pool_closed(executor):
            yield from _drain(executor.submit, queue, workers * WINDOW_PER_WORKER, suspects)
        if suspects and not started.is_set():
            raise RunnerError(_START_FAILED)
    for task in suspects:  # each alone, so a crash names its culprit
        executor = pool(1)
        with _pool_closed(executor):
            try:
                rec = executor.submit(execute_run, task).result()
            except BrokenProcessPool:
                rec = crash_record(task, "WorkerCrashed", _CRASHED)
            yield rec


@contextlib.contextmanager
def _pool_closed(executor: ProcessPoolExecutor) -> Iterator[None]:
    """Shut the pool down when done; when the runner is stopping (an interrupt, SIGTERM, a full
    disk, the consumer gone), terminate its workers first instead of waiting for their runs.
    """
    try:
        yield
    except BaseException:
        _terminate(executor)
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    executor.shutdown(wait=True, cancel_futures=True)


_CRASHED = "the worker process died while running this run (killed, out of memory, or a crash in native code)"
_START_FAILED = (
    "the worker processes died while starting, before any run: a study plugin that cannot be imported in a "
    "fresh interpreter, or a script that calls run_study() without `if __name__ == '__main__':` (worker "
    "processes import the main script again); see the workers' error above, or use executor='serial'"
)


def _drain(submit: Callable[..., Future[list[RunRecord]]], queue: Any, window: int, suspects: list[RunTask]) -> Records:
    """Keep ``window`` chunks in flight; on a broken pool, move the in-flight runs to ``suspects``."""
    inflight: dict[Future[list[RunRecord]], list[RunTask]] = {}
    chunker = Chunker()
    while queue or inflight:
        broken = False
        while queue and len(inflight) < window and not broken:
            chunk = chunker.take(queue)
            try:
                inflight[submit(execute_chunk, chunk)] = chunk
            except BrokenProcessPool:
                queue.extendleft(reversed(chunk))
                broken = True
        done, _ = wait(inflight, return_when=FIRST_COMPLETED)
        for fut in done:
            chunk = inflight.pop(fut)
            if isinstance(fut.exception(), BrokenProcessPool):
                suspects.extend(chunk)
                broken = True
                continue
            for rec in fut.result():
                chunker.seen(rec)
                yield rec
        if broken:
            wait(inflight)
            for fut, chunk in inflight.items():
                if fut.exception() is None:
                    yield from fut.result()
                else:
                    suspects.extend(chunk)
            return
