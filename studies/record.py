"""The record of one run: what a worker returns, the store keeps, and reports and tables read.

A record is plain data (JSON-ready values) so that it travels between processes and machines.
Its keys are the columns of the store's ``runs`` table (:data:`optframe.studies.store.RUN_COLUMNS`)
plus the trace (``trace_nfev``, ``trace_f``), which the store keeps in its ``traces`` table.
The run's key (``study``, ``algorithm``, ``problem``, ``repetition``) and its task's fields are
always present; a failed run has ``error_type`` and ``error_message`` instead of the results.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, TypedDict


class StageRecord(TypedDict):
    """One stage of the run's chain (``stages[i]`` in a report table)."""

    spec: str
    fun: float
    nfev: int
    njev: int
    nit: int
    time: float
    stop_reason: str
    success: bool | None


class TaskFields(TypedDict):
    """The run's key and its task, present in every record (made by ``RunTask.record_head``)."""

    study: str
    algorithm: str
    problem: str
    repetition: int
    algorithm_spec: str
    problem_spec: str
    seed: int
    seed_key: list[Any]
    tags: dict[str, Any]
    stopping: dict[str, Any]


class RunRecord(TaskFields, total=False):
    """One run, finished or failed: its task's fields, then what the run gave."""

    # the problem and the start
    n: int
    f_star: float | None
    x0: list[Any] | None
    # the result
    x: list[float]
    fun: float
    nfev: int
    njev: int
    nit: int
    success: bool | None
    stop_reason: str
    message: str
    time: float
    stages: list[StageRecord]
    trace_nfev: list[int]
    trace_f: list[float]
    extra: Any  # the problem's run_metrics (JSON-ready)
    # a failed run
    error_type: str
    error_message: str
    traceback: str
    # bookkeeping
    wall_time: float
    finished_at: float


#: What an executor yields: the finished runs' records (a generator, so the runner can close it early).
Records = Generator[RunRecord, None, None]
