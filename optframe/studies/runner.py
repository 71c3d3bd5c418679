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
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OptframeError
from .plugins import load_plugins
from .progress import Progress
from .store import Store, StoreFullError, is_disk_full
from .study import Study, Suite, load_study

#: What an executor yields: the finished runs' records (a generator, so the runner can close it early).
Records = Generator[dict[str, Any], None, None]

EXECUTORS = ("serial", "process", "dask")
_WINDOW_PER_WORKER = 4  # chunks in flight per worker: enough to hide latency, bounded memory
_CHUNK_SECONDS = 0.02  # cheap runs travel in chunks of about this much work (one message each)
_MAX_CHUNK = 32


class RunnerError(OptframeError, RuntimeError):
    """The runner itself cannot go on (an executor that cannot start, a missing dependency)."""


@dataclass(frozen=True)
class RunTask:
    """One run as plain, picklable data."""

    study: str
    algorithm: str
    problem: str
    repetition: int
    algorithm_spec: str
    problem_spec: str
    seed: int
    stopping: tuple[tuple[str, Any], ...]
    tags: tuple[tuple[str, Any], ...] = ()
    plugins: tuple[str, ...] = ()
    start: str = "none"
    start_points: int = 1
    success_atol: float | None = None
    nonfinite: str = "stop"
    x0: tuple[Any, ...] | None = None

    @property
    def key(self) -> tuple[str, str, str, int]:
        return (self.study, self.algorithm, self.problem, self.repetition)


@dataclass
class StudyRun:
    """What :func:`run_study` did."""

    study: str
    store: Path
    total: int
    skipped: int
    done: int
    failed: int
    failed_total: int
    wall_time: float

    def __str__(self) -> str:
        return (f"study {self.study!r}: {self.total} runs, {self.done} run now, {self.skipped} already stored; "
                f"{self.failed_total} failed ({self.failed} now); {self.wall_time:.2f} s; store {self.store}")


def expand(study: Study) -> list[RunTask]:
    """Every run of ``study``, problem-major (the order does not affect any result)."""
    return list(iter_tasks(study))


def iter_tasks(study: Study) -> Iterator[RunTask]:
    """The runs of ``study`` one by one, in the order of :func:`expand`, never all in memory."""
    for a, p in study.pairs():
        stopping = tuple(sorted(study.stopping_for(a, p).items()))
        tags = tuple({**p.tags, **a.tags}.items())
        for rep in range(study.repetitions):
            yield RunTask(study.name, a.label, p.label, rep, a.spec, p.spec, study.seed, stopping, tags,
                          study.plugins, study.start, study.start_points, study.success_atol,
                          study.nonfinite, p.x0)


class TaskQueue:
    """The runs still to hand out: a lazy iterator with a small look-ahead, used like a deque
    (``popleft``, ``[0]``, ``extendleft``, truth, and ``len`` from a count known up front).
    """

    def __init__(self, tasks: Iterable[RunTask], size: int | None = None):
        if size is None:
            tasks = list(tasks)
            size = len(tasks)
        self._it = iter(tasks)
        self._ahead: deque[RunTask] = deque()
        self._size = size

    @classmethod
    def of(cls, tasks: Iterable[RunTask]) -> TaskQueue:
        return tasks if isinstance(tasks, TaskQueue) else cls(tasks)

    def _fill(self) -> bool:
        if not self._ahead:
            task = next(self._it, None)
            if task is None:
                return False
            self._ahead.append(task)
        return True

    def __bool__(self) -> bool:
        return self._fill()

    def __len__(self) -> int:
        return self._size

    def __iter__(self) -> Iterator[RunTask]:
        while self:
            yield self.popleft()

    def __getitem__(self, i: int) -> RunTask:
        if i != 0 or not self._fill():
            raise IndexError(i)
        return self._ahead[0]

    def popleft(self) -> RunTask:
        if not self._fill():
            raise IndexError("no runs left")
        self._size -= 1
        return self._ahead.popleft()

    def extendleft(self, tasks: Iterable[RunTask]) -> None:
        tasks = list(tasks)
        self._size += len(tasks)
        self._ahead.extendleft(tasks)


# ---------------------------------------------------------------------- one run
_problems: dict[str, tuple[Any, Any]] = {}


def _problem(spec: str) -> Any:
    """Problems are stateless, so a worker builds each one once (IK problems are not free to build);
    the cached one is used only while its name still maps to the same registered factory.
    """
    from ..registry import make_problem, problems
    from ..spec import parse_stage

    factory = problems.get(parse_stage(spec).name)
    cached = _problems.get(spec)
    if cached is not None and cached[0] is factory:
        return cached[1]
    if len(_problems) > 64:
        _problems.clear()
    problem = make_problem(spec)
    _problems[spec] = (factory, problem)
    return problem


def execute_run(task: RunTask) -> dict[str, Any]:
    """Run ``task`` and return its record (plain data); a failing run returns its error instead."""
    from ..chain import Chain
    from ..result import Stopping
    from ..seeding import make_rng

    t0 = time.perf_counter()
    rec: dict[str, Any] = {
        "study": task.study, "algorithm": task.algorithm, "problem": task.problem, "repetition": task.repetition,
        "algorithm_spec": task.algorithm_spec, "problem_spec": task.problem_spec, "seed": task.seed,
        "seed_key": list(task.key), "tags": dict(task.tags), "stopping": dict(task.stopping),
    }
    try:
        load_plugins(task.plugins)
        problem = _problem(task.problem_spec)
        rec["n"], rec["f_star"] = problem.n, problem.f_star
        chain = Chain.from_spec(task.algorithm_spec)
        x0 = _start(task, problem)
        rec["x0"] = None if x0 is None else x0.tolist()
        rules = dict(task.stopping)
        if "target_gap" in rules:
            rules["target"] = problem.f_star + rules.pop("target_gap")
        result = chain.run(problem, x0=x0, seed=make_rng(task.seed, task.key), stopping=Stopping(**rules),
                           nonfinite=task.nonfinite, success_atol=task.success_atol)
        _fill(rec, result)
        metrics = getattr(problem, "run_metrics", None)
        if callable(metrics):
            rec["extra"] = _plain(metrics(result.x))
    except Exception as exc:  # a failing run is data, not the end of the study
        rec.update(error_type=_qualname(type(exc)), error_message=str(exc), traceback=traceback.format_exc())
    rec["wall_time"] = time.perf_counter() - t0
    return rec


def _start(task: RunTask, problem: Any) -> np.ndarray | None:
    if task.x0 is not None:
        return np.array(task.x0, dtype=float)
    if task.start == "none":
        return None
    from ..seeding import make_rng

    rng = make_rng(task.seed, (task.study, "start", task.problem, task.repetition))
    lower, upper = problem.lower, problem.upper
    X: np.ndarray = lower + rng.random((task.start_points, problem.n)) * (upper - lower)
    return X[0] if task.start_points == 1 else X


def _fill(rec: dict[str, Any], result: Any) -> None:
    rec.update(
        x=np.asarray(result.x, dtype=float).tolist(), fun=float(result.fun), nfev=int(result.nfev),
        njev=int(result.njev), nit=int(result.nit), success=_flag(result.success), stop_reason=result.stop_reason,
        message=result.message, time=float(result.time),
    )
    stages = result.stages or [result]
    rec["stages"] = [{"spec": s.method, "fun": float(s.fun), "nfev": int(s.nfev), "njev": int(s.njev),
                      "nit": int(s.nit), "time": float(s.time), "stop_reason": s.stop_reason,
                      "success": _flag(s.success)}
                     for s in stages]
    trace = np.asarray(result.trace, dtype=float).reshape(-1, 2)
    rec["trace_nfev"] = trace[:, 0].astype(np.int64).tolist()
    rec["trace_f"] = trace[:, 1].tolist()


def _flag(success: bool | None) -> bool | None:
    """``Result.success`` as stored: None (no judge: no known optimum and no target) stays None."""
    return None if success is None else bool(success)


def _plain(value: Any) -> Any:
    """JSON-ready data from a problem's ``run_metrics`` (numpy scalars and arrays included)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _qualname(cls: type) -> str:
    return cls.__qualname__ if cls.__module__ in ("builtins", "__main__") else f"{cls.__module__}.{cls.__qualname__}"


def crash_record(task: RunTask, error_type: str, message: str) -> dict[str, Any]:
    """The record of a run whose worker died (it cannot tell its own error)."""
    return {"study": task.study, "algorithm": task.algorithm, "problem": task.problem, "repetition": task.repetition,
            "algorithm_spec": task.algorithm_spec, "problem_spec": task.problem_spec, "seed": task.seed,
            "seed_key": list(task.key), "tags": dict(task.tags), "stopping": dict(task.stopping),
            "error_type": error_type, "error_message": message}


def execute_chunk(tasks: Sequence[RunTask]) -> list[dict[str, Any]]:
    """Several runs in one message to a worker (for runs much cheaper than a round trip)."""
    return [execute_run(t) for t in tasks]


class Chunker:
    """Sizes chunks from the runs seen so far of the same (study, algorithm, problem): one run
    per message until two of that pair have finished, then as many consecutive runs as take
    about ``_CHUNK_SECONDS`` by those estimates (so runs of a second or more go one by one, and
    a cheap pair's estimate never bundles the runs of a slow one that follows it in the queue).
    Chunking changes no result: every run is rebuilt from its own task.
    """

    _KNOWN = 2  # runs of a pair seen before its mean time is trusted

    def __init__(self) -> None:
        self.stats: dict[tuple[str, str, str], list[float]] = {}

    def seen(self, rec: dict[str, Any]) -> None:
        s = self.stats.setdefault((rec["study"], rec["algorithm"], rec["problem"]), [0.0, 0])
        s[0] += rec.get("wall_time") or 0.0
        s[1] += 1

    def estimate(self, task: RunTask) -> float | None:
        s = self.stats.get(task.key[:3])
        return None if s is None or s[1] < self._KNOWN else max(s[0] / s[1], 1e-6)

    def take(self, queue: Any) -> list[RunTask]:
        chunk = [queue.popleft()]
        used = self.estimate(chunk[0])
        while queue and used is not None and len(chunk) < _MAX_CHUNK:
            est = self.estimate(queue[0])
            if est is None or used + est > _CHUNK_SECONDS:
                break
            chunk.append(queue.popleft())
            used += est
        return chunk


# ---------------------------------------------------------------------- executors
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
    load_plugins(plugins)
    started.set()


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


def run_processes(tasks: Iterable[RunTask], workers: int, plugins: Sequence[str] = (),
                  **_: Any) -> Records:
    """Local worker processes; a run that kills its worker is re-run alone and recorded as an error."""
    ctx = _mp_context()
    started = ctx.Event()  # set by the first worker that starts: tells a crash from a failed start
    me = os.getpid()
    runner = (me, process_identity(me))

    def pool(size: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(size, mp_context=ctx, initializer=_init_worker,
                                   initargs=(tuple(plugins), started, runner))

    queue = TaskQueue.of(tasks)
    suspects: list[RunTask] = []
    while queue:
        executor = pool(max(1, min(workers, len(queue))))
        with _pool_closed(executor):
            yield from _drain(executor.submit, queue, workers * _WINDOW_PER_WORKER, suspects)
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
    "processes import the main script again); see the workers' error above, or use executor='serial'")


def _drain(submit: Callable[..., Future[list[dict[str, Any]]]], queue: Any, window: int,
           suspects: list[RunTask]) -> Records:
    """Keep ``window`` chunks in flight; on a broken pool, move the in-flight runs to ``suspects``."""
    inflight: dict[Future[list[dict[str, Any]]], list[RunTask]] = {}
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


def run_dask(tasks: Iterable[RunTask], workers: int, plugins: Sequence[str] = (), address: str | None = None,
             **_: Any) -> Records:
    """Dask distributed: the cluster at ``address``, or a local one on loopback.

    Each chunk runs in a child process of its Dask worker (:func:`execute_chunk_isolated`); the
    local cluster's workers are started non-daemonic so that they may have one. A remote
    cluster whose workers are daemonic runs chunks in the worker itself: a run that kills its
    worker is then found by Dask's retries and a re-run alone.
    """
    import dask

    # read by the nanny at every worker (re)start, so it holds for the whole run
    with dask.config.set({"distributed.worker.daemon": False}):
        yield from _run_dask(_import_distributed(), TaskQueue.of(tasks), workers, address)


def _run_dask(distributed: Any, queue: TaskQueue, workers: int, address: str | None) -> Records:
    import logging

    cluster = None
    try:
        if address:
            client = distributed.Client(address, timeout="30s")
        else:
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
            client = distributed.Client(cluster)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise RunnerError(f"cannot connect to the Dask scheduler {address or '(local cluster)'}: {exc}") from None
    try:
        # a remote cluster's size is its own, not this machine's core count
        slots = sum(client.nthreads().values()) if address else workers
        suspects: list[RunTask] = []
        yield from _drain_dask(client, distributed.as_completed, queue, max(1, slots) * _WINDOW_PER_WORKER, suspects)
        for task in suspects:  # each alone, nothing else in flight: a crash names its culprit
            yield _dask_alone(client, task)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _dask_alone(client: Any, task: RunTask) -> dict[str, Any]:
    from distributed import KilledWorker

    fut = client.submit(execute_chunk_isolated, [task], pure=False)
    try:
        records: list[dict[str, Any]] = fut.result()
        return records[0]
    except KilledWorker:
        return crash_record(task, "WorkerCrashed", _CRASHED)  # the same record as the process executor's
    finally:
        fut.release()


# A Dask worker's child process (one per worker process, made on first use, replaced after a crash).
_child: dict[str, ProcessPoolExecutor] = {}


def execute_chunk_isolated(tasks: Sequence[RunTask]) -> list[dict[str, Any]]:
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
        pool = _child["pool"] = ProcessPoolExecutor(1, mp_context=ctx, initializer=_init_worker,
                                                    initargs=(plugins, ctx.Event(), (me, process_identity(me))))
    return pool


def _drop_child() -> None:
    pool = _child.pop("pool", None)
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise RunnerError("the dask executor needs dask.distributed: pip install 'optframe[dask]'") from None
    return distributed


def _drain_dask(client: Any, as_completed: Any, queue: TaskQueue, window: int,
                suspects: list[RunTask]) -> Records:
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
        raise RunnerError("run_study() was called while a worker process was starting (it imports the main script "
                          "again): call it under `if __name__ == '__main__':`")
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
            raise StoreFullError(f"{db.path}: the disk is full ({exc}); {db.count()} runs are stored and kept "
                                 "(every stored run is complete); free some space and run the same command "
                                 "again to resume") from None


def _run_into(db: Store, study: Study | Suite, executor: str, workers: int, address: str | None, fresh: bool,
              retry_failed: bool, progress: bool | None, t0: float) -> StudyRun:
    """The body of :func:`run_study`, with the store open and locked."""
    parts: list[Iterator[RunTask]] = []
    skipped = failed_before = pending = 0
    for part in study.studies:
        db.begin(part, fresh=fresh, retry_failed=retry_failed)
        finished = db.finished(part.name)
        parts.append(t for t in iter_tasks(part) if (t.algorithm, t.problem, t.repetition) not in finished)
        skipped += len(finished)
        pending += max(0, part.n_runs - len(finished))
        failed_before += db.failed_count(part.name)
    tasks = TaskQueue((t for tasks in parts for t in tasks), size=pending)
    plugins = tuple(dict.fromkeys(p for part in study.studies for p in part.plugins))
    run = _pick(executor, tasks)
    done = failed = 0
    with Progress(study.n_runs, skipped, failed_before, enabled=progress) as bar, \
            contextlib.closing(run(tasks, workers=workers, plugins=plugins, address=address)) as records:
        for rec in records:
            db.write(rec)
            done += 1
            failed += rec.get("error_type") is not None
            bar.update(rec.get("error_type") is not None)
    return StudyRun(study.name, db.path, study.n_runs, skipped, done, failed, failed_before + failed,
                    time.perf_counter() - t0)


def _workers(workers: int | None) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise RunnerError(f"workers must be a positive integer, got {workers!r}")
    return workers


def _pick(executor: str, tasks: TaskQueue) -> Callable[..., Records]:
    if not tasks:  # nothing to do: no pool or cluster to start
        return run_serial
    executors: dict[str, Callable[..., Records]] = {"serial": run_serial, "process": run_processes,
                                                     "dask": run_dask}
    return executors[executor]
