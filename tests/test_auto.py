"""The default method ``auto``: a portfolio planned from the problem's properties."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe import Stopping
from optframe.algorithms.auto import plan
from optframe.errors import ParameterError
from optframe.minimize import DEFAULT_METHOD

from support import SHIFT, make_sphere


def test_auto_is_the_default():
    assert DEFAULT_METHOD == "auto"
    res = optframe.minimize(lambda x: float(np.dot(x - 0.25, x - 0.25)), [(-1, 1)] * 2, seed=0)
    assert res.method == "auto" and res.nfev == 10_000 and res.fun < 1e-12  # no target: the whole budget


def test_plan_follows_what_the_problem_offers():
    assert "bfgs(memory=True, budget=1000)" in plan(5, 10_000, has_gradient=True)
    assert "descent(cap=1000)" in plan(5, 10_000, has_gradient=False)  # smoothness unknown
    assert "lm(memory=True, budget=1000)" in plan(5, 10_000, has_gradient=True, has_residuals=True)
    mlsl = "sample(batch=20)>descent(cap=1000)"
    assert plan(5, 10_000, has_gradient=False, explorer="em").endswith(
        f"(em(m=auto, max_iter=auto)>bobyqa(top=3, memory=True, budget=1000)>{mlsl})*(grow=2, max_population=160)"
    )
    assert plan(5, 10_000, has_gradient=False, explorer="cma").endswith(f"(cma>descent(cap=1000)>{mlsl})*(grow=2)")
    # the first descent (from the start point or the box centre) comes before any sample
    assert plan(2, 2_000, has_gradient=False).startswith("descent(cap=200)>sample(batch=20)")
    assert plan(10, 1_000, has_gradient=True).startswith("bfgs(memory=True, budget=100)>sample(batch=1)")
    no_first = dict(has_gradient=False, first=False)
    assert plan(2, 2_000, **no_first).startswith("sample(batch=20)")
    assert plan(10, 1_000, **no_first).startswith("sample(batch=30)")  # 3 n
    assert plan(10, 400, **no_first).startswith("sample(batch=20)")  # 5 % of the budget
    assert plan(10, 1_000, has_gradient=True, first=False).startswith("sample(batch=1)")
    assert "axis_scan(grid=64, polish=10, budget=1000)" in plan(5, 10_000, has_gradient=True)
    assert "axis_scan(grid=8," in plan(10, 2_000, has_gradient=True)
    assert plan(3, 1_000, has_gradient=True, probe="off").startswith(
        "bfgs(memory=True, budget=100)>(cmaes(active=True)>"
    )
    assert plan(3, 1_000, has_gradient=True, probe="off", first=False).startswith("(cmaes(active=True)>")
    # the explorer: optframe's own CMA-ES by default (numpy only, so always there)
    assert plan(5, 10_000, has_gradient=False).endswith(f"(cmaes(active=True)>descent(cap=1000)>{mlsl})*(grow=2)")


def test_the_first_descent_starts_at_the_box_centre_or_x0():
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm("auto").run(problem, seed=0, stopping=Stopping(max_evals=2000, target=1e-10))
    assert r.stop_reason == "target" and np.allclose(rec.all_points[0], 0.0)  # the centre of [-1, 1]^3
    assert r.stages[0].method.startswith("scipy:lbfgsb") and r.nfev == rec.nfev < 100  # no sample needed
    problem, rec = make_sphere(with_gradient=False)
    x0 = np.array([0.9, 0.9, -0.9])
    optframe.minimize(problem, x0=x0, seed=0, max_evals=2000, target=1e-10)
    assert np.allclose(rec.all_points[0], x0)


def test_every_planned_stage_is_in_the_result_and_the_budget_is_exact():
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm("auto(explorer=em)").run(problem, seed=3, stopping=Stopping(max_evals=3000))
    assert r.nfev == rec.nfev == 3000 and r.stop_reason == "budget"
    names = [s.method.split("(")[0] for s in r.stages]
    # descent: L-BFGS-B, then BOBYQA only where its gradient did not vanish (a smooth sphere: L-BFGS-B alone)
    assert names[0] == "scipy:lbfgsb" and names[1] == "sample" and "axis_scan" in names and "em" in names
    assert sum(s.nfev for s in r.stages) == r.nfev and np.all(np.abs(rec.all_points) <= 1)
    assert np.allclose(r.x, SHIFT, atol=1e-6)


def test_auto_stops_at_the_target_and_is_reproducible():
    problem, rec = make_sphere()
    a = optframe.make_algorithm("auto").run(problem, seed=7, stopping=Stopping(max_evals=5000, target=1e-10))
    assert a.stop_reason == "target" and a.nfev == rec.nfev < 5000
    b = optframe.make_algorithm("auto").run(make_sphere()[0], seed=7, stopping=Stopping(max_evals=5000, target=1e-10))
    assert (a.fun, a.nfev) == (b.fun, b.nfev)


def test_auto_needs_a_budget_or_time_limit():
    problem, _ = make_sphere()
    with pytest.raises(ParameterError, match="never stops"):
        optframe.make_algorithm("auto(probe='off')").run(problem, seed=0, stopping=Stopping())


def test_auto_on_the_hedar_michalewicz5():
    p = optframe.make_problem("hedar:michalewicz(n=5)")
    wins = sum(optframe.minimize(p, seed=s, max_evals=20_000, target=p.f_star + 1e-7).success for s in range(3))
    assert wins == 3


def test_a_smooth_problem_without_gradient_gets_lbfgsb():
    assert "scipy:lbfgsb(memory=True" in plan(4, 10_000, has_gradient=False, smooth=True)
    assert "bobyqa(memory=True" in plan(4, 10_000, has_gradient=False, smooth=False)
    assert "descent" not in plan(4, 10_000, has_gradient=False, smooth=False)  # no finite differences
    assert "bfgs(memory=True" in plan(4, 10_000, has_gradient=True, smooth=True)
