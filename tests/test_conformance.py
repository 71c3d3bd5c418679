"""The conformance suite: every registered algorithm (and alias) obeys the contracts.

It is parametrised over the registry, so every new plugin is checked automatically:
every evaluated point lies inside the bounds; the budget is never exceeded, counted
independently of the evaluator by wrapping the user's function; nfev/njev equal that count;
the same seed gives the identical result and different seeds differ for stochastic
algorithms; ``success`` agrees with the known optimum.
"""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.extras import available
from optframe.registry import algorithms

from support import SHIFT, make_sphere

BUDGET = 300
NAMES = algorithms.names()


def _run(name: str, seed: int, *, with_gradient: bool = True, budget: int = BUDGET, x0=None):
    problem, rec = make_sphere(with_gradient)
    result = optframe.make_algorithm(name).run(
        problem, x0=x0, seed=seed, stopping=optframe.Stopping(max_evals=budget, max_iter=200)
    )
    return result, rec


@pytest.fixture(params=NAMES)
def name(request):
    # A plugin whose optional package (an extra, e.g. pycma for ``cma``) is missing is skipped.
    missing = [m for m in getattr(algorithms.get(request.param), "requires", ()) if not available(m)]
    if missing:
        pytest.skip(f"{request.param} needs {', '.join(missing)}")
    return request.param


@pytest.mark.parametrize("with_gradient", [True, False], ids=["analytic", "fd"])
def test_points_inside_bounds_and_budget_respected(name, with_gradient):
    result, rec = _run(name, seed=1, with_gradient=with_gradient)
    pts = rec.all_points
    assert pts.size, f"{name} evaluated nothing"
    assert np.all(pts >= -1.0) and np.all(pts <= 1.0), f"{name} evaluated outside the bounds"
    assert rec.nfev <= BUDGET, f"{name} exceeded the budget: {rec.nfev} > {BUDGET}"
    assert result.nfev == rec.nfev
    if with_gradient:
        assert result.njev == rec.grad_calls


def test_tiny_budget_is_exact(name):
    result, rec = _run(name, seed=2, budget=7)
    assert rec.nfev <= 7 and result.nfev == rec.nfev


def test_same_seed_same_result_and_seeds_matter(name):
    a, rec_a = _run(name, seed=3)
    b, rec_b = _run(name, seed=3)
    np.testing.assert_array_equal(a.x, b.x)
    assert (a.fun, a.nfev, a.njev, a.nit, a.stop_reason) == (b.fun, b.nfev, b.njev, b.nit, b.stop_reason)
    np.testing.assert_array_equal(rec_a.all_points, rec_b.all_points)
    if optframe.make_algorithm(name).stochastic:
        c, rec_c = _run(name, seed=4)
        n = min(len(rec_a.all_points), len(rec_c.all_points))
        assert not np.array_equal(rec_a.all_points[:n], rec_c.all_points[:n]), f"{name} ignores its seed"


def test_success_agrees_with_the_known_optimum(name):
    result, _ = _run(name, seed=5)
    assert isinstance(result.success, bool)
    assert result.success == (abs(result.fun - 0.0) <= 1e-6)
    assert result.fun == pytest.approx(float(((result.x - SHIFT) ** 2).sum()), abs=1e-15)


def test_starts_from_a_point_and_a_population(name):
    point = np.array([0.9, 0.9, 0.9])
    result, rec = _run(name, seed=6, x0=point)
    assert np.all(rec.all_points >= -1.0) and np.all(rec.all_points <= 1.0)
    assert result.nfev == rec.nfev <= BUDGET and np.isfinite(result.fun)
    population = np.random.default_rng(0).uniform(-1, 1, (6, 3))
    result, rec = _run(name, seed=6, x0=population)
    assert np.all(rec.all_points >= -1.0) and np.all(rec.all_points <= 1.0)
    assert result.nfev == rec.nfev <= BUDGET


def test_result_fields(name):
    result, _ = _run(name, seed=7)
    assert result.stop_reason in optframe.result.STOP_REASONS
    assert result.message
    assert result.time >= 0
    assert result.trace.ndim == 2 and result.trace.shape[1] == 2
    if len(result.trace):
        assert result.trace[-1, 1] == result.fun
        assert np.all(np.diff(result.trace[:, 1]) < 0)
