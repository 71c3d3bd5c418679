"""Benchmark: the default IK method on random PUMA 560 targets, and the all-solutions search.

Issue 5: on random reachable PUMA targets (joint values uniform in the limits), solved from
scratch with no initial guess, the default method's median solve time is at most 1 ms; all 8
solutions of the Table 5 pose (limits released) are found in at most 20 ms.

* ``test_puma_random_targets`` solves ``TARGETS`` targets (seeded per target, so a repeat
  follows the same path), keeps each target's minimum time over ``REPEATS`` passes (the
  least disturbed by other processes on a shared machine), and asserts 100 % success and a
  median <= 1 ms. The full 1000-target run is ``studies/scripts/ik_puma.py``.
* ``test_table5_all_solutions`` times the all-solutions search for several seeds: 8 solutions,
  each below 1e-9 m / 1e-9 rad, the slowest seed (min over repeats) <= 20 ms.
* ``test_lm_evaluator_path`` times the general evaluator-based ``lm`` for comparison.

Under ``--benchmark-disable`` (CI's smoke run) a few targets run once and only correctness is
asserted. Run with ``python -m pytest tests/benchmarks/test_ik_speed.py --benchmark-only``.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from optframe.ik import get_robot, make_target, solve_ik
from optframe.ik.paper import PUMA_JOINTS_DEG

TARGETS, SMOKE_TARGETS = 200, 5
REPEATS = 3
MEDIAN_LIMIT_S = 1e-3
ALL_SOLUTIONS_LIMIT_S = 20e-3


def puma_targets(k: int) -> np.ndarray:
    arm = get_robot("puma560")
    Q = arm.lower + np.random.default_rng(0).random((k, 6)) * (arm.upper - arm.lower)
    return arm.fk(Q)


def min_times(fn, items, repeats: int) -> list[float]:
    best = [float("inf")] * len(items)
    for _ in range(repeats):
        for i, item in enumerate(items):
            t0 = time.perf_counter()
            fn(i, item)
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def test_puma_random_targets(benchmark):
    arm = get_robot("puma560")
    T = puma_targets(SMOKE_TARGETS if benchmark.disabled else TARGETS)
    results = {}

    def solve(i, Ti):
        results[i] = solve_ik(arm, Ti, seed=10_000 + i)

    def run():
        return min_times(solve, list(T), 1 if benchmark.disabled else REPEATS)

    times = benchmark.pedantic(run, rounds=1, iterations=1)
    assert all(r.success and r.inside_limits for r in results.values())
    assert all(r.position_error <= 1e-6 and r.rotation_error <= 1e-6 for r in results.values())
    median = statistics.median(times)
    benchmark.extra_info.update(
        targets=len(T),
        median_ms=median * 1e3,
        max_ms=max(times) * 1e3,
        median_iterations=statistics.median(r.iterations for r in results.values()),
    )
    if not benchmark.disabled:
        assert median <= MEDIAN_LIMIT_S, f"median solve time {median * 1e3:.3f} ms"


def test_table5_all_solutions(benchmark):
    arm = get_robot("puma560")
    target = make_target(joints=np.radians(PUMA_JOINTS_DEG), arm=arm)
    seeds = [0] if benchmark.disabled else list(range(10))
    results = {}

    def solve(i, seed):
        results[i] = solve_ik(arm, target, seed=seed, all_solutions=True, release_limits=True)

    times = benchmark.pedantic(
        lambda: min_times(solve, seeds, 1 if benchmark.disabled else REPEATS), rounds=1, iterations=1
    )
    for r in results.values():
        assert len(r.solutions) == 8
        assert max(s.position_error for s in r.solutions) < 1e-9
        assert max(s.rotation_error for s in r.solutions) < 1e-9
    benchmark.extra_info.update(median_ms=statistics.median(times) * 1e3, max_ms=max(times) * 1e3)
    if not benchmark.disabled:
        assert max(times) <= ALL_SOLUTIONS_LIMIT_S, f"slowest all-solutions search {max(times) * 1e3:.2f} ms"


def test_lm_evaluator_path(benchmark):
    """The general path (an IKProblem, the evaluator, ``lm`` from random starts) for comparison."""
    arm = get_robot("puma560")
    T = puma_targets(SMOKE_TARGETS if benchmark.disabled else 20)
    results = {}

    def run():
        return min_times(lambda i, Ti: results.__setitem__(i, solve_ik(arm, Ti, method="lm", seed=i)), list(T), 1)

    times = benchmark.pedantic(run, rounds=1, iterations=1)
    assert sum(r.success for r in results.values()) >= 0.8 * len(T)
    benchmark.extra_info.update(median_ms=statistics.median(times) * 1e3)
