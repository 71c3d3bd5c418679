"""The evaluator's bookkeeping cost against calling the problem directly (issue 2).

Targets: at most 10 % over the bare call on a 10-point batch of a 6-D function, and at most
2 us per scalar call. Measured as paired minimum times in the same run (see timing.py);
the figures go to ``extra_info``. Run with ``pytest tests/benchmarks --benchmark-only``.
"""

from __future__ import annotations

import numpy as np

import optframe
from timing import paired_min_times


def _problem():
    return optframe.make_problem("hedar:hartmann6")


def test_batch_overhead_on_a_6d_function(benchmark):
    problem = _problem()
    ev = optframe.Evaluator(problem)
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (10, 6))
    benchmark(ev.batch, X)
    if benchmark.disabled:
        return
    bare, counted = paired_min_times(lambda: problem.evaluate(X), lambda: ev.batch(X))
    ratio = counted / bare
    benchmark.extra_info.update(bare_us=bare * 1e6, evaluator_us=counted * 1e6, ratio=ratio)
    print(f"\n10x6 batch: bare {bare * 1e6:.2f} us, evaluator {counted * 1e6:.2f} us, ratio {ratio:.3f}")
    assert ratio <= 1.10


def test_scalar_call_overhead(benchmark):
    problem = _problem()
    ev = optframe.Evaluator(problem)
    x = np.random.default_rng(1).uniform(problem.lower, problem.upper)
    benchmark(ev, x)
    if benchmark.disabled:
        return
    bare, counted = paired_min_times(lambda: problem.evaluate(x), lambda: ev(x), inner=500)
    overhead_us = (counted - bare) * 1e6
    benchmark.extra_info.update(bare_us=bare * 1e6, evaluator_us=counted * 1e6, overhead_us=overhead_us)
    print(f"\nscalar: bare {bare * 1e6:.2f} us, evaluator {counted * 1e6:.2f} us, overhead {overhead_us:.2f} us")
    assert overhead_us <= 2.0
