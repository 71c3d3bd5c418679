"""Benchmark: one vectorised call on 10,000 points vs 10,000 scalar calls, Hedar suite at n = 10.

Issue 3 asks that evaluating 10,000 points of a 10-D function in one vectorised call be at
least 50 times faster than 10,000 scalar calls ``problem.evaluate(x)`` of the same function,
measured in the same run, for every Hedar function defined for n = 10 (the 14 variable-
dimension ones; Powell needs a multiple of 4 and the rest have fixed small dimensions).

* ``test_vectorised_call`` and ``test_scalar_calls`` put both sides in pytest-benchmark's table.
* ``test_speedup`` measures the ratio with :func:`measure_speedup` (``time.perf_counter``),
  stores it in ``benchmark.extra_info`` and asserts it is at least 50; a summary table is
  printed after the module.

Under ``--benchmark-disable`` (CI's smoke run) every test runs once on a few points and the
ratio is not asserted, since timings of tiny batches mean nothing.

Run with ``python -m pytest tests/benchmarks/test_hedar_vectorised.py --benchmark-only``.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np
import pytest

from optframe.problems.hedar import FAMILY, HedarProblem, load_facts

N = 10
POINTS = 10_000
SMOKE_POINTS = 50
MIN_SPEEDUP = 50.0


def defined_for(dims: dict, n: int) -> bool:
    """Whether a function with this dimension rule exists in dimension ``n``."""
    if dims["kind"] == "fixed":
        return dims["n"] == n
    if dims["kind"] == "multiple_of_4":
        return n >= 4 and n % 4 == 0
    return n >= dims["min"]


IDS = [hid for hid, info in load_facts()["functions"].items() if defined_for(info["dims"], N)]


@dataclass(frozen=True)
class SpeedUp:
    """Timings of one function: ``speedup = scalar_s / vectorised_s``."""

    name: str
    points: int
    vectorised_s: float
    scalar_s: float

    @property
    def speedup(self) -> float:
        return self.scalar_s / self.vectorised_s


def measure_speedup(problem: HedarProblem, X: np.ndarray, repeats: int = 7, chunks: int = 10) -> SpeedUp:
    """Time one vectorised call on ``X`` against ``len(X)`` scalar calls, in this process.

    The vectorised side is the best of ``repeats`` calls; the scalar side runs the rows in
    ``chunks`` equal chunks and scales the median chunk, so a pause from another process on
    the shared machine inflates neither side.
    """
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        problem.evaluate(X)
        best = min(best, time.perf_counter() - t0)
    chunk_times = []
    for part in np.array_split(X, chunks):
        t0 = time.perf_counter()
        for x in part:
            problem.evaluate(x)
        chunk_times.append((time.perf_counter() - t0) / len(part))
    return SpeedUp(problem.name, len(X), best, float(np.median(chunk_times)) * len(X))


def points(problem: HedarProblem, benchmark) -> np.ndarray:
    k = SMOKE_POINTS if benchmark.disabled else POINTS
    return np.random.default_rng(2011).uniform(problem.lower, problem.upper, size=(k, problem.n))


def scalar_loop(problem: HedarProblem, X: np.ndarray) -> np.ndarray:
    return np.array([problem.evaluate(x) for x in X])


@pytest.fixture(scope="module")
def speedups(request):
    """Collects the measured speed-ups and prints them as a table after the module."""
    results: list[SpeedUp] = []
    yield results
    plugins = request.config.pluginmanager
    reporter, capture = plugins.get_plugin("terminalreporter"), plugins.get_plugin("capturemanager")
    if not results or reporter is None:
        return
    lines = [f"Hedar n = {N}: one vectorised call vs {POINTS} scalar calls (same run)"]
    lines += [
        f"  {r.name:26s} vectorised {r.vectorised_s * 1e3:8.3f} ms   scalar {r.scalar_s * 1e3:8.1f} ms"
        f"   speed-up {r.speedup:6.0f}x"
        for r in sorted(results, key=lambda r: r.speedup)
    ]
    with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
        reporter.write_line("")
        for line in lines:
            reporter.write_line(line)


def test_defined_for_n10():
    assert len(IDS) == 14 and "powell" not in IDS and "sphere" in IDS


@pytest.mark.parametrize("hedar_id", IDS)
def test_vectorised_call(benchmark, hedar_id):
    problem = FAMILY[hedar_id](n=N)
    X = points(problem, benchmark)
    benchmark.group = "hedar n=10: one vectorised call"
    values = benchmark.pedantic(problem.evaluate, args=(X,), rounds=15, warmup_rounds=1)
    assert values.shape == (X.shape[0],) and np.isfinite(values).all()


@pytest.mark.parametrize("hedar_id", IDS)
def test_scalar_calls(benchmark, hedar_id):
    problem = FAMILY[hedar_id](n=N)
    X = points(problem, benchmark)
    benchmark.group = "hedar n=10: scalar calls"
    values = benchmark.pedantic(scalar_loop, args=(problem, X), rounds=1)
    np.testing.assert_array_equal(values, problem.evaluate(X))


@pytest.mark.parametrize("hedar_id", IDS)
def test_speedup(benchmark, hedar_id, speedups):
    problem = FAMILY[hedar_id](n=N)
    X = points(problem, benchmark)
    benchmark.group = "hedar n=10: speed-up measurement"
    result = benchmark.pedantic(measure_speedup, args=(problem, X), rounds=1)
    assert result.vectorised_s > 0 and result.scalar_s > 0
    if benchmark.disabled:
        return  # smoke run: a few points, no meaningful ratio
    benchmark.extra_info.update(
        points=result.points, vectorised_s=result.vectorised_s, scalar_s=result.scalar_s, speedup=result.speedup
    )
    speedups.append(result)
    assert result.speedup >= MIN_SPEEDUP, (
        f"{problem.name}: vectorised call only {result.speedup:.1f}x faster than {result.points} scalar calls"
    )
