"""Test-only plugins for the study tests, loaded by studies through ``plugins = [".../_study_problems.py"]``.

Worker processes (and Dask workers) start from a clean interpreter, so these plugins reach them
only through the study's ``plugins`` key, which the runner imports in every worker.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

import optframe
from optframe.registry import algorithms, problems


class Sphere(optframe.Problem):
    """Shifted sphere on [-1, 1]^n, f* = 0."""

    def __init__(self, n: int = 2, shift: float = 0.3):
        super().__init__(-1.0, 1.0, n=n, name=f"studytest:sphere(n={n})", f_star=0.0, x_star=np.full(n, shift))
        self.shift = shift

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return ((X - self.shift) ** 2).sum(axis=1)

    def run_metrics(self, x: np.ndarray) -> dict:
        return {"distance": float(np.linalg.norm(np.asarray(x) - self.shift)), "n": np.int64(self.n)}


class Slow(Sphere):
    """The sphere with a pause per batch (for resume tests)."""

    def __init__(self, n: int = 2, delay: float = 0.005):
        super().__init__(n)
        self.delay = delay

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        time.sleep(self.delay)
        return super()._evaluate(X)


class Busy(Sphere):
    """The sphere with a CPU-bound pure-Python loop per batch (for speed-up measurements)."""

    def __init__(self, n: int = 2, work: int = 20_000):
        super().__init__(n)
        self.work = work

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        s = 0
        for i in range(self.work):
            s += i * i % 7
        return super()._evaluate(X) + 0.0 * s


class NoStar(optframe.Problem):
    """A problem whose optimum is not known (f_star None): no targets can be judged."""

    def __init__(self, n: int = 2):
        super().__init__(-1.0, 1.0, n=n, name="studytest:nostar")

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return (X**2).sum(axis=1) + 1.0


@dataclass(frozen=True)
class FailParams(optframe.Params):
    after: int = optframe.param(10, "evaluations before raising", low=0)


class Fail(optframe.Algorithm[FailParams]):
    """Evaluates a few points, then raises (a buggy plugin)."""

    name = "studytest_fail"

    def run(self, evaluator, start, rng, stopping):
        if self.params.after:
            span = evaluator.upper - evaluator.lower
            evaluator.batch(evaluator.lower + rng.random((self.params.after, evaluator.n)) * span)
        raise RuntimeError(f"boom after {self.params.after} evaluations")


class Crash(optframe.Algorithm):
    """Kills its own process (a crash in native code, an OOM kill)."""

    name = "studytest_crash"

    def run(self, evaluator, start, rng, stopping):
        os._exit(3)


def register() -> None:
    for name, factory in (
        ("studytest:sphere", Sphere),
        ("studytest:slow", Slow),
        ("studytest:busy", Busy),
        ("studytest:nostar", NoStar),
    ):
        if name not in problems:
            optframe.register_problem(name, factory)
    for cls in (Fail, Crash):
        if cls.name not in algorithms:
            optframe.register_algorithm(cls.name, cls)


def unregister() -> None:
    """Remove every ``studytest`` plugin from this process (a serial run registers them here), so
    that tests that walk the registry never meet them (``studytest_crash`` ends its process)."""
    from optframe.studies.plugins import forget_plugins

    for registry in (problems, algorithms):
        for name in registry.names():
            if name.startswith("studytest"):
                registry.remove(name)
    forget_plugins()


# Registered only when a study loads this file as a plugin; the tests import it for its helpers.
if __name__.startswith("_optframe_plugin_"):
    register()


# ---------------------------------------------------------------------- helpers for the tests
PLUGIN = os.path.abspath(__file__)


def study_text(
    name: str = "tiny",
    *,
    repetitions: int = 2,
    algorithms: str | None = None,
    problems: str | None = None,
    stopping: str = "max_evals = 200",
    extra: str = "",
) -> str:
    """A small study file using these plugins."""
    algorithms = (
        algorithms
        or """
[[algorithms]]
label = "rs"
spec = "random_search(batch=20)"

[[algorithms]]
label = "rs b={b}"
spec = "random_search(batch={b})"
grid = { b = [5, 50] }
"""
    )
    problems = (
        problems
        or """
[[problems]]
label = "sphere2"
spec = "studytest:sphere(n=2)"

[[problems]]
label = "sphere3"
spec = "studytest:sphere(n=3)"
stopping = { max_evals = 300 }
"""
    )
    return (
        f'name = "{name}"\nseed = 11\nrepetitions = {repetitions}\ntargets = [1e-1, 1e-2]\n'
        f"plugins = [{PLUGIN!r}]\n{extra}\n[stopping]\n{stopping}\n{algorithms}\n{problems}"
    )


def snapshot(path) -> tuple[list, list]:
    """A store's content without the columns that measure time (they differ between runs)."""
    import json
    import sqlite3

    db = sqlite3.connect(str(path))
    try:
        cols = [r[1] for r in db.execute("PRAGMA table_info(runs)")]
        keep = [c for c in cols if c not in ("time", "wall_time", "finished_at", "traceback")]
        rows = []
        for row in db.execute(f"SELECT {', '.join(keep)} FROM runs ORDER BY study, algorithm, problem, repetition"):
            d = dict(zip(keep, row, strict=True))
            if d["stages"] is not None:
                d["stages"] = [{k: v for k, v in s.items() if k != "time"} for s in json.loads(d["stages"])]
            rows.append(d)
        traces = db.execute("SELECT * FROM traces ORDER BY study, algorithm, problem, repetition, i").fetchall()
    finally:
        db.close()
    return rows, traces
