"""The axis scan: a grid along each axis (global in 1-D), then bounded Brent polishes."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe import Stopping

from support import Recorder, make_sphere


def separable_wells(X):
    """sum_i of a 1-D function with many local minima and its global one at 0.37 (a narrow well)."""
    t = X - 0.37
    per_axis = 0.5 * t**2 + 2 * (1 - np.cos(9 * np.pi * t)) - 3 * np.exp(-((t / 0.05) ** 2))
    return np.sum(per_axis, axis=1) + 3 * X.shape[1]


def test_one_sweep_solves_a_separable_multimodal_function():
    rec = Recorder(separable_wells)
    p = optframe.FunctionProblem(rec.fun, [(-2.0, 2.0)] * 4, vectorized=True, name="wells", f_star=0.0)
    r = optframe.make_algorithm("axis_scan(grid=60)").run(p, seed=0, stopping=Stopping(max_evals=5000))
    assert r.fun < 1e-8 and np.allclose(r.x, 0.37, atol=1e-4)
    assert r.nfev == rec.nfev and np.all(np.abs(rec.all_points) <= 2)
    local = optframe.make_algorithm("bobyqa").run(p, x0=[-1.5] * 4, seed=0, stopping=Stopping(max_evals=5000))
    assert local.fun > 1  # a local method from the same kind of start stays in a local minimum


def test_grid_from_the_budget_and_exact_cap():
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm("axis_scan").run(problem, seed=0, stopping=Stopping(max_evals=37))
    assert r.nfev == rec.nfev == 37 and r.stop_reason == "budget"
    scan = optframe.make_algorithm("axis_scan").stages[0]
    assert scan._grid(10_000, 5) == 64 and scan._grid(2_000, 10) == 8 and scan._grid(4_000, 5) == 20


@pytest.mark.parametrize("spec", ["axis_scan(polish=0, grid=11)", "axis_scan(candidates=1, max_iter=1)"])
def test_grid_points_and_sweeps(spec):
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm(spec).run(problem, seed=0, stopping=Stopping(max_evals=2000))
    if "polish=0" in spec:
        grid = np.linspace(-1, 1, 11)
        assert np.all(np.isin(np.round(rec.all_points[1:], 12), np.round(grid, 12)) | np.isclose(rec.all_points[1:], 0))
    else:
        assert r.nit == 1 and r.fun < 1e-12
