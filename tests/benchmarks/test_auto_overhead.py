"""The default method's framework overhead per evaluation (issue 12, Performance).

A 10-D function that costs 20 us per point, the whole call included (a Rastrigin value, then a
timed spin up to 20 us a point from the call's start, so its cost is the same in a batch and
alone); a 10,000-evaluation run of ``auto`` (no target: the whole budget) against 10,000 bare
calls of the function, and the same for CMA-ES BIPOP (pycma), all in one process after a
warm-up (pycma's import and option parsing are not charged). Each is the minimum of a few
interleaved rounds (a shared machine only ever adds time). Asserted: the issue's target, a ratio
of at most 1.5 (measured 1.22-1.23 at load 1.5 since ``cmaes``'s generation is compiled; 1.6-2.5
before, 5.0 with ``auto(explorer=cma)``), and, as a regression guard that holds under load too,
that ``auto`` costs at most half what pycma's CMA-ES costs per evaluation.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import optframe

COST = 20e-6
N = 10
BUDGET = 10_000
ROUNDS = 3
TARGET_RATIO = 1.5  # issue 12: at most 1.5 times the bare call per evaluation


def spin_rastrigin(X):
    end = time.perf_counter() + COST * np.shape(X)[0]  # the whole call, Rastrigin included, costs COST a point
    X = np.atleast_2d(X)
    out = np.sum(X * X - 10 * np.cos(2 * np.pi * X), axis=1) + 10 * X.shape[1]
    while time.perf_counter() < end:
        pass
    return out


def _problem():
    return optframe.FunctionProblem(spin_rastrigin, [(-5.12, 5.12)] * N, vectorized=True, name="spin-rastrigin")


def _run(spec, budget, seed=0):
    t0 = time.perf_counter()
    r = optframe.make_algorithm(spec).run(_problem(), seed=seed, stopping=optframe.Stopping(max_evals=budget))
    return (time.perf_counter() - t0) / r.nfev


def _bare(calls):
    x = np.full((1, N), 0.3)
    t0 = time.perf_counter()
    for _ in range(calls):
        spin_rastrigin(x)
    return (time.perf_counter() - t0) / calls


def test_auto_overhead_per_evaluation(benchmark):
    pytest.importorskip("cma")
    if benchmark.disabled:
        benchmark(_run, "auto", 300)  # a smoke run
        return
    _run("auto", 2_000), _run("cma:bipop", 2_000)  # warm-up
    rounds = [(_bare(BUDGET), _run("auto", BUDGET), _run("cma:bipop", BUDGET)) for _ in range(ROUNDS - 1)]
    rounds.append(
        (
            _bare(BUDGET),
            benchmark.pedantic(_run, args=("auto", BUDGET), rounds=1, iterations=1),
            _run("cma:bipop", BUDGET),
        )
    )
    bare, auto, cma = (min(column) for column in zip(*rounds, strict=True))
    ratio, cma_ratio = auto / bare, cma / bare
    benchmark.extra_info.update(
        bare_us=bare * 1e6, auto_us=auto * 1e6, cma_us=cma * 1e6, ratio=ratio, cma_ratio=cma_ratio
    )
    print(
        f"\nper evaluation: bare {bare * 1e6:.1f} us, auto {auto * 1e6:.1f} us (ratio {ratio:.2f}), "
        f"cma:bipop {cma * 1e6:.1f} us (ratio {cma_ratio:.2f})"
    )
    assert auto <= 0.5 * cma
    assert ratio <= TARGET_RATIO
