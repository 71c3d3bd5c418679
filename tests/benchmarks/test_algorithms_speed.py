"""Speed of EM and MDFP (issue 4).

Targets:

* one EM run with m = 10 and 30 iterations on a 2-D Hedar function (Booth, Table 2's function),
  without the local search: median at most 1 ms (the paper reports 0.31 s in Matlab 6.5).
  Asserted, and missed by a little on this machine: medians of 1.04-1.07 ms, minima 0.98-0.99 ms. An
  iteration is about 31 us: ~22 us of numpy calls for Eqs. 6-8 (some 35 calls on arrays of
  10-200 numbers, 0.3-1.8 us each, whatever their size) and ~7 us for the batch of 9 values;
  a compiled kernel would take the 22 us to ~2 us (a numba prototype did), at the price of
  the array formulation issue 4 asks for;
* one MDFP step (Steps 9-14: one ``value_and_grad`` through the evaluator plus the O(n^2)
  update) at most 3 times one gradient evaluation of the problem, measured as paired minimum
  times in the same run (see timing.py). Asserted on the paper's MDFP application, the
  PUMA 560 inverse-kinematics problem (Figs. 8-11); the ratios on Hedar functions, whose
  gradients cost a few microseconds so that the evaluator's bookkeeping and the value
  MDFP also needs weigh more, are recorded in ``extra_info`` and printed, not asserted.

Under ``--benchmark-disable`` every test runs its function once and nothing is timed.
Run with ``python -m pytest tests/benchmarks/test_algorithms_speed.py --benchmark-only``.
"""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.algorithm import Start
from optframe.algorithms.em import EM
from optframe.algorithms.mdfp import MDFP
from optframe.result import Stopping
from timing import paired_min_times

EM_MEDIAN_LIMIT_S = 1e-3
STEP_RATIO_LIMIT = 3.0
STEPS = 200  # MDFP steps per timed run (the first value_and_grad is amortised over them)


def test_em_run_m10_30_iterations_on_booth(benchmark):
    """One run is ``EM.run`` on a fresh evaluator and generator; making those (the caller's
    set-up, about 8 us, mostly ``default_rng``) is not timed."""
    problem = optframe.make_problem("hedar:booth")
    em = EM(m=10, max_iter=30)
    runs = []

    def fresh_run():
        ev = optframe.Evaluator(problem)
        runs.append(ev)
        return (ev, Start(), np.random.default_rng(len(runs)), Stopping()), {}

    benchmark.pedantic(em.run, setup=fresh_run, rounds=1 if benchmark.disabled else 500)
    ev = runs[-1]
    assert ev.nfev == 10 + 30 * 9 and ev.nit == 30
    if benchmark.disabled:
        return
    median = benchmark.stats.stats.median
    benchmark.extra_info.update(median_ms=median * 1e3, min_ms=benchmark.stats.stats.min * 1e3, paper_matlab_s=0.3130)
    print(f"\nEM m=10, 30 iterations on Booth: median {median * 1e3:.3f} ms, min {benchmark.stats.stats.min * 1e3:.3f} ms")
    assert median <= EM_MEDIAN_LIMIT_S


def _mdfp_timing(spec: str) -> tuple[float, float, float]:
    """Seconds per MDFP step, per ``problem.gradient`` call and per ``problem.value_and_gradient``."""
    problem = optframe.make_problem(spec)
    finite = np.isfinite(problem.lower) & np.isfinite(problem.upper)
    x = np.where(finite, 0.5 * (np.where(finite, problem.lower, 0) + np.where(finite, problem.upper, 0)), 0.0) + 0.1
    # a tiny fixed step keeps MDFP stepping (no convergence, no bound) for all STEPS steps
    mdfp, start, stopping = MDFP(step=1e-5, gtol=1e-300, max_iter=STEPS), Start(x[None, :]), Stopping()

    def steps() -> None:
        ev = optframe.Evaluator(problem)
        mdfp.run(ev, start, np.random.default_rng(0), stopping)
        assert ev.nit == STEPS

    def gradients() -> None:
        for _ in range(STEPS):
            problem.gradient(x)

    def values_and_gradients() -> None:
        for _ in range(STEPS):
            problem.value_and_gradient(x)

    step, grad = paired_min_times(steps, gradients, rounds=15, inner=1)
    _, fg = paired_min_times(steps, values_and_gradients, rounds=5, inner=1)
    return step / STEPS, grad / STEPS, fg / STEPS


@pytest.mark.parametrize("spec, asserted", [
    ("ik:puma560", True),
    ("hedar:booth", False),
    ("hedar:beale", False),
    ("hedar:michalewicz(n=5)", False),
])
def test_mdfp_step_against_one_gradient(benchmark, spec, asserted):
    problem = optframe.make_problem(spec)
    x0 = problem.lower + 0.4 * (problem.upper - problem.lower) if problem.has_finite_bounds else np.zeros(problem.n)
    mdfp = MDFP(step=1e-5, gtol=1e-300, max_iter=10)
    benchmark(lambda: mdfp.run(optframe.Evaluator(problem), Start(x0[None, :]), np.random.default_rng(0), Stopping()))
    if benchmark.disabled:
        return
    step, grad, fg = _mdfp_timing(spec)
    ratio = step / grad
    benchmark.extra_info.update(step_us=step * 1e6, gradient_us=grad * 1e6, value_and_gradient_us=fg * 1e6,
                                ratio_to_gradient=ratio, ratio_to_value_and_gradient=step / fg)
    print(f"\n{spec}: MDFP step {step * 1e6:.1f} us, gradient {grad * 1e6:.1f} us (ratio {ratio:.2f}), "
          f"value and gradient {fg * 1e6:.1f} us (ratio {step / fg:.2f})")
    if asserted:
        assert ratio <= STEP_RATIO_LIMIT
