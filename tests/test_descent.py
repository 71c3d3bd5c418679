"""The ``descent`` local stage: L-BFGS-B on forward differences, then BOBYQA unless its gradient vanished."""

from __future__ import annotations

import numpy as np

import optframe
from optframe import Stopping

from support import Recorder


def _problem(f, n=4, lo=-2.0, hi=3.0):
    rec = Recorder(f)
    return optframe.FunctionProblem(rec.fun, [(lo, hi)] * n, vectorized=True, name="t", f_star=0.0), rec


def _quadratic(X):
    return np.sum((X - 0.4) ** 2 * np.arange(1, X.shape[1] + 1), axis=1)


def _kinked(X):
    return np.max(np.abs(X - 0.4), axis=1) + 0.1 * np.sum(np.abs(X - 0.4), axis=1)


def test_smooth_function_needs_only_lbfgsb():
    problem, rec = _problem(_quadratic)
    r = optframe.make_algorithm("descent").run(problem, seed=0, stopping=Stopping(max_evals=5000))
    assert [s.method.split("(")[0] for s in r.stages] == ["scipy:lbfgsb"]
    assert r.stages[0].stop_reason == "gtol" and r.fun < 1e-9 and r.nfev == rec.nfev < 200
    assert np.allclose(rec.all_points[0], 0.5)  # no start point: the box centre


def test_kinked_function_falls_back_to_bobyqa():
    problem, rec = _problem(_kinked)
    r = optframe.make_algorithm("descent").run(problem, seed=0, stopping=Stopping(max_evals=5000))
    names = [s.method.split("(")[0] for s in r.stages]
    assert names == ["scipy:lbfgsb", "bobyqa"] and r.stages[0].stop_reason != "gtol"
    assert r.stages[1].fun < r.stages[0].fun and r.fun < 1e-6  # BOBYQA improved on where L-BFGS-B stopped
    assert r.nfev == rec.nfev == sum(s.nfev for s in r.stages)
    pts = rec.all_points
    assert np.all(pts >= -2.0) and np.all(pts <= 3.0)


def test_each_part_keeps_its_cap_and_the_run_budget_is_exact():
    problem, rec = _problem(_kinked, n=6)
    r = optframe.make_algorithm("descent(cap=40)").run(problem, seed=0, stopping=Stopping(max_evals=5000))
    assert sum(s.nfev for s in r.stages) <= 40  # the cap covers both parts
    problem, rec = _problem(_kinked, n=6)
    r = optframe.make_algorithm("descent").run(problem, seed=0, stopping=Stopping(max_evals=55))
    assert r.nfev == rec.nfev == 55 and r.stop_reason == "budget"


def test_basin_memory_skips_a_known_basin_in_a_chain():
    problem, rec = _problem(_quadratic)
    r = optframe.make_algorithm("descent>descent").run(problem, seed=0, stopping=Stopping(max_evals=5000))
    assert r.stages[-1].nfev == 0 and "basin" in r.stages[-1].message  # it would start where the first ended
    problem, _ = _problem(_quadratic)
    r = optframe.make_algorithm("descent>descent(remember=False)").run(
        problem, seed=0, stopping=Stopping(max_evals=5000)
    )
    assert r.stages[-1].nfev > 0
