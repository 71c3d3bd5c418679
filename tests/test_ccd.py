"""CCD: cyclic coordinate descent with bounded 1-D searches, and the problem's closed-form hook."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.result import Stopping

from support import SHIFT, make_sphere


def test_separable_problem_is_solved_in_one_sweep():
    problem, rec = make_sphere()
    r = optframe.make_algorithm("ccd").run(problem, x0=(0.9, 0.9, -0.9))
    assert r.success and r.stop_reason == "ftol" and r.nit == 2  # one sweep solves, the next confirms
    np.testing.assert_allclose(r.x, SHIFT, atol=1e-7)
    assert np.all(rec.all_points >= -1) and np.all(rec.all_points <= 1)
    assert r.nfev == rec.nfev and r.njev == 0


def test_coupled_problem_converges():
    r = optframe.make_algorithm("ccd(max_iter=500)").run(optframe.make_problem("hedar:booth"), x0=(-5.0, 5.0))
    assert r.fun < 1e-8


def test_bound_minimum_and_fixed_variables():
    def f(X):
        return ((X - np.array([2.0, 0.25, 0.0])) ** 2).sum(1)

    problem = optframe.FunctionProblem(f, [(-1, 1), (0, 1), (0.5, 0.5)], vectorized=True)
    r = optframe.make_algorithm("ccd").run(problem, x0=(0.0, 0.0, 0.5))
    np.testing.assert_allclose(r.x, [1.0, 0.25, 0.5], atol=1e-7)


def test_unbounded_variables_use_a_window_around_the_point():
    problem = optframe.FunctionProblem(
        lambda X: ((X - 3.0) ** 2).sum(1), [(None, None), (-10, None)], vectorized=True, f_star=0.0
    )
    r = optframe.make_algorithm("ccd(max_iter=200)").run(problem)
    assert r.success


class HookedQuadratic(optframe.Problem):
    """``sum (x - c)^2`` that offers the closed-form coordinate minimiser (counts its calls)."""

    def __init__(self):
        super().__init__(-1.0, 1.0, n=3, name="hooked", f_star=0.0, x_star=[SHIFT])
        self.calls = []

    def _evaluate(self, X):
        return ((X - SHIFT) ** 2).sum(1)

    def ccd_update(self, x, i):
        self.calls.append(i)
        return SHIFT[i] + (5.0 if i == 2 else 0.0)  # coordinate 2's answer lies outside the box


def test_the_problem_hook_replaces_the_1d_search():
    problem = HookedQuadratic()
    r = optframe.make_algorithm("ccd").run(problem, x0=(0.9, 0.9, -0.9))
    assert problem.calls == [0, 1, 2, 0, 1, 2]  # two sweeps
    np.testing.assert_allclose(r.x[:2], SHIFT[:2])
    assert r.x[2] == 1.0  # 5.1 projected onto the box, accepted since it improves on -0.9
    assert r.nfev == 1 + 3 and r.nit == 2  # the start, one evaluation per changed coordinate
    rejected = HookedQuadratic()
    r = optframe.make_algorithm("ccd").run(rejected, x0=(0.9, 0.9, 0.9))
    assert r.x[2] == 0.9  # 1.0 would be worse than 0.9: the hook's value is not kept
    off = optframe.make_algorithm("ccd(use_hook=False)").run(HookedQuadratic(), x0=(0.9, 0.9, 0.9))
    assert off.nfev > 10 and off.success


def test_ccd_respects_the_budget_and_the_iteration_cap():
    problem, rec = make_sphere()
    r = optframe.make_algorithm("ccd").run(problem, x0=(0.9, 0.9, 0.9), stopping=Stopping(max_evals=17))
    assert r.stop_reason == "budget" and r.nfev == rec.nfev == 17
    r = optframe.make_algorithm("ccd(max_iter=1, ftol=0)").run(optframe.make_problem("hedar:booth"), x0=(-5, 5))
    assert r.stop_reason == "max_iter" and r.nit == 1


def test_ccd_is_deterministic_and_starts_at_the_centre():
    problem = optframe.make_problem("hedar:matyas")
    a = optframe.make_algorithm("ccd").run(problem, seed=1)
    b = optframe.make_algorithm("ccd").run(problem, seed=2)
    assert a.fun == b.fun and a.nfev == b.nfev
    assert not optframe.make_algorithm("ccd").stochastic


def test_parameters_are_validated():
    with pytest.raises(optframe.ParameterError):
        optframe.make_algorithm("ccd(xatol=0)")
    with pytest.raises(optframe.ParameterError):
        optframe.make_algorithm("ccd(maxfun=0)")
