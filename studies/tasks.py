"""A study's runs as tasks: plain, picklable data any worker rebuilds into a run, handed out lazily."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optframe.errors import OptframeError

from .record import RunRecord
from .study import Study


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

    def record_head(self) -> RunRecord:
        """A record of this task's run holding its task's fields (:class:`TaskFields`), which every record has."""
        return {
            "study": self.study,
            "algorithm": self.algorithm,
            "problem": self.problem,
            "repetition": self.repetition,
            "algorithm_spec": self.algorithm_spec,
            "problem_spec": self.problem_spec,
            "seed": self.seed,
            "seed_key": list(self.key),
            "tags": dict(self.tags),
            "stopping": dict(self.stopping),
        }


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
        return (
            f"study {self.study!r}: {self.total} runs, {self.done} run now, {self.skipped} already stored; "
            f"{self.failed_total} failed ({self.failed} now); {self.wall_time:.2f} s; store {self.store}"
        )


def expand(study: Study) -> list[RunTask]:
    """Every run of ``study``, problem-major (the order does not affect any result)."""
    return list(iter_tasks(study))


def iter_tasks(study: Study) -> Iterator[RunTask]:
    """The runs of ``study`` one by one, in the order of :func:`expand`, never all in memory."""
    for a, p in study.pairs():
        stopping = tuple(sorted(study.stopping_for(a, p).items()))
        tags = tuple({**p.tags, **a.tags}.items())
        for rep in range(study.repetitions):
            yield RunTask(
                study.name,
                a.label,
                p.label,
                rep,
                a.spec,
                p.spec,
                study.seed,
                stopping,
                tags,
                study.plugins,
                study.start,
                study.start_points,
                study.success_atol,
                study.nonfinite,
                p.x0,
            )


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
