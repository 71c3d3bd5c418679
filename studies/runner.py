"""The study runner: a study expands into independent runs, executed anywhere, stored by the parent.

A run is a :class:`RunTask`: plain data (spec strings, numbers) that any worker rebuilds into a
problem and a chain, so the same task gives the same result on every executor. Its generator is
``SeedSequence(seed, (study, algorithm label, problem label, repetition))``; with
``start = "uniform"`` its start point comes from ``SeedSequence(seed, (study, "start", problem
label, repetition))``, so every algorithm starts a repetition from the same point.

:func:`execute_run` never raises for a failing run: the error (type, message, traceback) goes
into the run's record, which the parent stores like any other.

Executors yield records as runs finish; only the parent writes the store. Worker processes
(``process``: a ``ProcessPoolExecutor`` on a forkserver, else spawn, context; ``dask``:
``distributed``) receive tasks in chunks sized so that a chunk holds about 20 ms of work (one run
per message when runs are slower), which keeps the per-run cost of the round trip small. A
run that kills its worker process is found by re-running the runs that were in flight one at a
time, and stored as a ``WorkerCrashed`` error. On Dask, each worker runs its chunks in a child
process of its own, so a run that kills its process kills that child, never the Dask worker: the
worker finds the culprit the same way and returns the same records as the process executor
(no worker restarts, no lost results, no hang). A chunk whose Dask worker is killed from
outside is retried by Dask and, if it still fails, re-run alone.

Workers never outlive the runner: each one watches the runner's process (a parent-death signal
where Linux offers one, and a watchdog thread everywhere) and exits when it is gone, whether it
was killed (SIGKILL, the OOM killer) or stopped. SIGTERM stops ``optframe study run`` like
Ctrl-C: the workers are terminated, stored runs are kept, the exit code is 130.

Runs are expanded lazily (a study's tasks are generated as the executor asks for them), and
only one runner at a time works on a store (see :meth:`Store.lock`).

Scripts that call :func:`run_study` with worker processes need the usual multiprocessing guard
``if __name__ == "__main__":`` (workers import the main script again); ``optframe study run``
needs nothing.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sqlite3
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from .dask_executor import execute_chunk_isolated, run_dask
from .dask_executor import import_distributed as _import_distributed
from .execute import Chunker, crash_record, execute_chunk, execute_run
from .progress import Progress
from .record import Records, RunRecord, StageRecord
from .store import Store, StoreFullError, is_disk_full
from .study import Study, Suite, load_study
from .tasks import RunnerError, RunTask, StudyRun, TaskQueue, expand, iter_tasks
from .workers import die_with, process_identity, run_processes, run_serial

EXECUTORS = ("serial", "process", "dask")


# ---------------------------------------------------------------------- the study
def run_study(
    study: Study | Suite | str | Path,
    *,
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    store: str | Path | None = None,
    fresh: bool = False,
    retry_failed: bool = False,
    progress: bool | None = None,
) -> StudyRun:
    """Run every run of ``study`` not yet in ``store`` (default ``results/<name>.sqlite``).

    A :class:`~optframe.studies.study.Suite` runs the runs of all its studies through one
    executor (one pool of workers) into one store.

    Parameters
    ----------
    study : Study, Suite or path
    executor : {"serial", "process", "dask"}
    workers : int, optional
        Worker processes (default: ``os.cpu_count()``); for Dask, the local cluster's size.
    address : str, optional
        Dask scheduler address (``tcp://host:8786``); without it a local cluster is started.
    store : path, optional
    fresh : bool
        Discard the runs stored for this study (needed when the study file changed).
    retry_failed : bool
        Discard the stored runs that failed, so that they run again.
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).
    """
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise RunnerError(
            "run_study() was called while a worker process was starting (it imports the main script "
            "again): call it under `if __name__ == '__main__':`"
        )
    if not isinstance(study, (Study, Suite)):
        study = load_study(study)
    if executor not in EXECUTORS:
        raise RunnerError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if executor == "dask":
        _import_distributed()  # before the store is touched
    workers = _workers(workers)
    t0 = time.perf_counter()
    path = Path(store or study.default_store)
    with Store(path) as db, db.lock():
        try:
            return _run_into(db, study, executor, workers, address, fresh, retry_failed, progress, t0)
        except sqlite3.Error as exc:
            if not is_disk_full(exc):
                raise
            raise StoreFullError(
                f"{db.path}: the disk is full ({exc}); {db.count()} runs are stored and kept "
                "(every stored run is complete); free some space and run the same command "
                "again to resume"
            ) from None


def _run_into(
    db: Store,
    study: Study | Suite,
    executor: str,
    workers: int,
    address: str | None,
    fresh: bool,
    retry_failed: bool,
    progress: bool | None,
    t0: float,
) -> StudyRun:
    """The body of :func:`run_study`, with the store open and locked."""
    parts: list[Iterator[RunTask]] = []
    skipped = failed_before = pending = 0
    for part in study.studies:
        db.begin(part, fresh=fresh, retry_failed=retry_failed)
        finished = db.finished(part.name)
        parts.append(_unfinished(part, finished))
        skipped += len(finished)
        pending += max(0, part.n_runs - len(finished))
        failed_before += db.failed_count(part.name)
    tasks = TaskQueue((t for tasks in parts for t in tasks), size=pending)
    plugins = tuple(dict.fromkeys(p for part in study.studies for p in part.plugins))
    run = _pick(executor, tasks)
    done = failed = 0
    with (
        Progress(study.n_runs, skipped, failed_before, enabled=progress) as bar,
        contextlib.closing(run(tasks, workers=workers, plugins=plugins, address=address)) as records,
    ):
        for rec in records:
            db.write(rec)
            done += 1
            failed += rec.get("error_type") is not None
            bar.update(rec.get("error_type") is not None)
    return StudyRun(
        study.name, db.path, study.n_runs, skipped, done, failed, failed_before + failed, time.perf_counter() - t0
    )


def _unfinished(part: Study, finished: set[tuple[str, str, int]]) -> Iterator[RunTask]:
    """The tasks of ``part`` not in its ``finished`` set (a function, so each part's generator
    holds its own set: a generator expression in the loop would read the last part's).
    """
    return (t for t in iter_tasks(part) if (t.algorithm, t.problem, t.repetition) not in finished)


def _workers(workers: int | None) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise RunnerError(f"workers must be a positive integer, got {workers!r}")
    return workers


def _pick(executor: str, tasks: TaskQueue) -> Callable[..., Records]:
    if not tasks:  # nothing to do: no pool or cluster to start
        return run_serial
    executors: dict[str, Callable[..., Records]] = {"serial": run_serial, "process": run_processes, "dask": run_dask}
    return executors[executor]


# The tasks, the records and the executors live in their own modules; their names stay importable here.
__all__ = [
    "EXECUTORS",
    "Chunker",
    "Records",
    "RunRecord",
    "RunTask",
    "RunnerError",
    "StageRecord",
    "StudyRun",
    "TaskQueue",
    "crash_record",
    "die_with",
    "execute_chunk",
    "execute_chunk_isolated",
    "execute_run",
    "expand",
    "iter_tasks",
    "process_identity",
    "run_dask",
    "run_processes",
    "run_serial",
    "run_study",
]
