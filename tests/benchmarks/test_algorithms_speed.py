"""Speed of EM and MDFP (issues 4 and 13).

Targets:

* one EM run with m = 10 and 30 iterations on a 2-D Hedar function (Booth, Table 2's function),
  without the local search: under 0.5 ms (the paper reports 0.31 s in Matlab 6.5). Measured
  against the run's own floor in the same process: the 31 evaluator batches the run makes
  (10 points, then 30 of 9), without EM's arithmetic, timed interleaved with the run (paired
  minima, see timing.py). Asserted: the run costs at most ``EM_FLOOR_RATIO`` times its
  evaluations (the floor is 0.22-0.23 ms here, so 2.2 is the 0.5 ms target); the median of the
  run goes to ``extra_info`` and is printed. Issue 13 moved Eqs. 6-8 into a compiled kernel
  (``optframe.algorithms._em_kernels``): the numpy version took 1.04-1.07 ms (ratio ~4.6), some
  35 numpy calls of 0.3-1.8 us per iteration;
* the kernels' first call in a fresh process (a subprocess): with numba's cache warm it loads
  the machine code instead of compiling it. Asserted: the warm process hits the cache and
  misses nothing; under ``--benchmark-only`` also a process with an empty cache
  (``NUMBA_CACHE_DIR`` pointed at a fresh directory: compiling), whose first call must cost at
  least ``COLD_WARM_RATIO`` times the warm one. Both figures (wall and CPU) are printed;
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

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import optframe
from optframe.algorithm import Start
from optframe.algorithms.em import EM
from optframe.algorithms.mdfp import MDFP
from optframe.result import Stopping

from timing import paired_min_times

EM_FLOOR_RATIO = 2.2  # an EM run against its own evaluations: 0.5 ms over a 0.22-0.23 ms floor here
COLD_WARM_RATIO = 4.0  # compiling the kernels against loading them from the cache (measured: ~10)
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

    # The floor: the same 31 batches through a fresh evaluator, without EM's arithmetic.
    rng = np.random.default_rng(5)
    width = problem.upper - problem.lower
    first = problem.lower + rng.random((10, 2)) * width
    moved = [problem.lower + rng.random((9, 2)) * width for _ in range(30)]

    def evaluations_only() -> None:
        ev = optframe.Evaluator(problem)
        ev.batch(first)
        for Y in moved:
            ev.batch(Y)
            ev.iteration()

    def one_run() -> None:
        em.run(optframe.Evaluator(problem), Start(), np.random.default_rng(1), Stopping())

    run_min, floor = paired_min_times(one_run, evaluations_only, rounds=300, inner=1)
    ratio = run_min / floor
    benchmark.extra_info.update(
        median_ms=median * 1e3, min_ms=run_min * 1e3, floor_ms=floor * 1e3, ratio_to_floor=ratio, paper_matlab_s=0.3130
    )
    print(
        f"\nEM m=10, 30 iterations on Booth: median {median * 1e3:.3f} ms, min {run_min * 1e3:.3f} ms; "
        f"its 31 evaluator batches alone {floor * 1e3:.3f} ms (ratio {ratio:.2f}, limit {EM_FLOOR_RATIO})"
    )
    assert ratio <= EM_FLOOR_RATIO


_FIRST_CALL = """
import json, time
import numpy as np
import optframe
from optframe.algorithm import Start
from optframe.result import Stopping
c0, t0 = time.process_time(), time.perf_counter()
from optframe.algorithms import _em_kernels
from optframe.algorithms.em import EM
problem = optframe.make_problem("hedar:booth")
def run():
    EM(m=10, max_iter=30).run(optframe.Evaluator(problem), Start(), np.random.default_rng(0), Stopping())
c1, t1 = time.process_time(), time.perf_counter()
run()
c2, t2 = time.process_time(), time.perf_counter()
run()
c3, t3 = time.process_time(), time.perf_counter()
stats = _em_kernels.step.stats
print(json.dumps({"import_s": t1 - t0, "first_s": t2 - t1, "second_s": t3 - t2,
                  "import_cpu_s": c1 - c0, "first_cpu_s": c2 - c1, "second_cpu_s": c3 - c2,
                  "hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values()),
                  "cache": stats.cache_path}))
"""


def _first_call(env: dict[str, str] | None = None) -> dict:
    """A fresh interpreter: the kernels' import (numba's with it) and first EM run, then a
    second run; the first call's own cost is the import plus the first run minus the second."""
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_CALL],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, **(env or {})},
    )
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["wall_s"] = r["import_s"] + r["first_s"] - r["second_s"]
    r["cpu_s"] = r["import_cpu_s"] + r["first_cpu_s"] - r["second_cpu_s"]
    return r


def test_em_kernels_first_call_warm_and_cold_cache(benchmark, tmp_path):
    _first_call()  # makes sure the cache holds the kernels (compiles them in a fresh checkout)
    warm = benchmark.pedantic(_first_call, rounds=1 if benchmark.disabled else 3)
    assert warm["misses"] == 0 and warm["hits"] >= 1, warm  # loaded, not compiled
    if benchmark.disabled:
        return
    cold = _first_call({"NUMBA_CACHE_DIR": str(tmp_path)})
    assert cold["misses"] >= 1 and cold["hits"] == 0, cold  # an empty cache: compiled
    benchmark.extra_info.update(warm=warm, cold=cold)
    print(
        f"\nfirst EM call in a fresh process (import of numba and the kernels + first run): warm cache "
        f"{warm['wall_s']:.3f} s wall, {warm['cpu_s']:.3f} s CPU (numba import {warm['import_cpu_s']:.3f} s CPU); "
        f"cold cache {cold['wall_s']:.3f} s wall, {cold['cpu_s']:.3f} s CPU; cache {warm['cache']}"
    )
    assert cold["cpu_s"] >= COLD_WARM_RATIO * warm["cpu_s"]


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


@pytest.mark.parametrize(
    "spec, asserted",
    [
        ("ik:puma560", True),
        ("hedar:booth", False),
        ("hedar:beale", False),
        ("hedar:michalewicz(n=5)", False),
    ],
)
def test_mdfp_step_against_one_gradient(benchmark, spec, asserted):
    problem = optframe.make_problem(spec)
    x0 = problem.lower + 0.4 * (problem.upper - problem.lower) if problem.has_finite_bounds else np.zeros(problem.n)
    mdfp = MDFP(step=1e-5, gtol=1e-300, max_iter=10)
    benchmark(lambda: mdfp.run(optframe.Evaluator(problem), Start(x0[None, :]), np.random.default_rng(0), Stopping()))
    if benchmark.disabled:
        return
    step, grad, fg = _mdfp_timing(spec)
    ratio = step / grad
    benchmark.extra_info.update(
        step_us=step * 1e6,
        gradient_us=grad * 1e6,
        value_and_gradient_us=fg * 1e6,
        ratio_to_gradient=ratio,
        ratio_to_value_and_gradient=step / fg,
    )
    print(
        f"\n{spec}: MDFP step {step * 1e6:.1f} us, gradient {grad * 1e6:.1f} us (ratio {ratio:.2f}), "
        f"value and gradient {fg * 1e6:.1f} us (ratio {step / fg:.2f})"
    )
    if asserted:
        assert ratio <= STEP_RATIO_LIMIT
