"""A run's fixed cost: parameter sets resolve their annotations once per class.

``optframe.params._hints`` caches ``typing.get_type_hints`` per parameters class; a run of
``auto`` builds a dozen parameter sets (its plan's stages). Measured in one process: short runs
of ``auto`` that reach their target after about 10 evaluations (BBOB f1, n = 2), with the cache
and with it bypassed (every parameter set resolving its annotations again, as before), rounds
interleaved, the minimum of each kept. Reported: the ratio; asserted: the cache is no slower.
"""

from __future__ import annotations

import time

import pytest

import optframe
import optframe.params

RUNS = 50
ROUNDS = 5


def _short_runs() -> float:
    problem = optframe.make_problem("bbob:f1(n=2, instance=1)")
    stopping = optframe.Stopping(max_evals=2000, target=problem.f_star + 1e-6)
    t0 = time.perf_counter()
    for seed in range(RUNS):
        optframe.make_algorithm("auto").run(problem, seed=seed, stopping=stopping)
    return (time.perf_counter() - t0) / RUNS


def test_annotation_cache_cuts_a_short_runs_cost(benchmark, monkeypatch):
    pytest.importorskip("cocoex")
    if benchmark.disabled:
        benchmark(_short_runs)
        return
    _short_runs()  # warm-up: imports, compiled kernels
    cached, uncached = [], []
    for _ in range(ROUNDS):
        cached.append(_short_runs())
        with monkeypatch.context() as m:
            m.setattr(optframe.params, "_hints", optframe.params.typing.get_type_hints)
            uncached.append(_short_runs())
    benchmark.pedantic(_short_runs, rounds=1, iterations=1)
    ratio = min(cached) / min(uncached)
    benchmark.extra_info.update(cached_ms=min(cached) * 1e3, uncached_ms=min(uncached) * 1e3, ratio=ratio)
    print(f"\nshort auto run: cached annotations {ratio:.2f} of the uncached run's time")
    assert ratio <= 1.0
