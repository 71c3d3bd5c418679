"""One run executed: its problem and chain built from the task, run, and its record filled in.

:func:`execute_run` never raises for a failing run: the error (type, message, traceback) goes
into the run's record, which the parent stores like any other.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Sequence
from typing import Any

import numpy as np

from .plugins import load_plugins
from .record import RunRecord, StageRecord
from .tasks import RunTask

_CHUNK_SECONDS = 0.02  # cheap runs travel in chunks of about this much work (one message each)
_MAX_CHUNK = 32
_problems: dict[str, tuple[Any, Any]] = {}


def _problem(spec: str) -> Any:
    """Problems are stateless, so a worker builds each one once (IK problems are not free to build);
    the cached one is used only while its name still maps to the same registered factory.
    """
    from optframe.registry import make_problem, problems
    from optframe.spec import parse_stage

    factory = problems.get(parse_stage(spec).name)
    cached = _problems.get(spec)
    if cached is not None and cached[0] is factory:
        return cached[1]
    if len(_problems) > 64:
        _problems.clear()
    problem = make_problem(spec)
    _problems[spec] = (factory, problem)
    return problem


def execute_run(task: RunTask) -> RunRecord:
    """Run ``task`` and return its record (plain data); a failing run returns its error instead."""
    from optframe.chain import build_chain
    from optframe.result import Stopping
    from optframe.seeding import make_rng

    t0 = time.perf_counter()
    rec = task.record_head()
    try:
        load_plugins(task.plugins)
        problem = _problem(task.problem_spec)
        rec["n"], rec["f_star"] = problem.n, problem.f_star
        chain = build_chain(task.algorithm_spec)
        x0 = _start(task, problem)
        rec["x0"] = None if x0 is None else x0.tolist()
        rules = dict(task.stopping)
        if "target_gap" in rules:
            rules["target"] = problem.f_star + rules.pop("target_gap")
        result = chain.run(
            problem,
            x0=x0,
            seed=make_rng(task.seed, task.key),
            stopping=Stopping(**rules),
            nonfinite=task.nonfinite,
            success_atol=task.success_atol,
        )
        _fill(rec, result)
        metrics = getattr(problem, "run_metrics", None)
        if callable(metrics):
            rec["extra"] = _plain(metrics(result.x))
    except Exception as exc:  # a failing run is data, not the end of the study
        rec.update({"error_type": _qualname(type(exc)), "error_message": str(exc), "traceback": traceback.format_exc()})
    rec["wall_time"] = time.perf_counter() - t0
    return rec


def _start(task: RunTask, problem: Any) -> np.ndarray | None:
    if task.x0 is not None:
        return np.array(task.x0, dtype=float)
    if task.start == "none":
        return None
    from optframe.seeding import make_rng

    rng = make_rng(task.seed, (task.study, "start", task.problem, task.repetition))
    lower, upper = problem.lower, problem.upper
    X: np.ndarray = lower + rng.random((task.start_points, problem.n)) * (upper - lower)
    return X[0] if task.start_points == 1 else X


def _fill(rec: RunRecord, result: Any) -> None:
    rec.update(
        {
            "x": np.asarray(result.x, dtype=float).tolist(),
            "fun": float(result.fun),
            "nfev": int(result.nfev),
            "njev": int(result.njev),
            "nit": int(result.nit),
            "success": _flag(result.success),
            "stop_reason": result.stop_reason,
            "message": result.message,
            "time": float(result.time),
        }
    )
    stages = result.stages or [result]
    rec["stages"] = [
        StageRecord(
            spec=s.method,
            fun=float(s.fun),
            nfev=int(s.nfev),
            njev=int(s.njev),
            nit=int(s.nit),
            time=float(s.time),
            stop_reason=s.stop_reason,
            success=_flag(s.success),
        )
        for s in stages
    ]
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


def crash_record(task: RunTask, error_type: str, message: str) -> RunRecord:
    """The record of a run whose worker died (it cannot tell its own error)."""
    rec = task.record_head()
    rec["error_type"], rec["error_message"] = error_type, message
    return rec


def execute_chunk(tasks: Sequence[RunTask]) -> list[RunRecord]:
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

    def seen(self, rec: RunRecord) -> None:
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
