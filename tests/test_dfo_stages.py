"""The derivative-free local stages usable after '>': bobyqa, newuoa, sbplx, cobyqa, powell."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe import Stopping

from support import SHIFT, make_sphere

STAGES = ["bobyqa", "newuoa", "sbplx", "cobyqa", "powell"]


@pytest.mark.parametrize("name", STAGES)
def test_refines_the_handed_over_point_without_gradients(name):
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm(f"em(m=6, max_iter=3)>{name}").run(problem, seed=0, stopping=Stopping(max_evals=3000))
    em, local = r.stages
    first_local = rec.all_points[em.nfev]
    np.testing.assert_allclose(first_local, em.x)  # starts at EM's best point
    assert r.fun < 1e-10 and np.allclose(r.x, SHIFT, atol=1e-4)
    assert r.nfev == rec.nfev and r.njev == 0 and np.all(np.abs(rec.all_points) <= 1)


@pytest.mark.parametrize("name", STAGES)
def test_own_cap_is_exact_and_the_chain_goes_on(name):
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm(f"{name}(maxeval=9)>bfgs").run(
        problem, x0=[0.9, 0.9, -0.9], seed=0, stopping=Stopping(max_evals=500)
    )
    assert r.stages[0].nfev == 9 and r.stages[0].stop_reason == "budget"
    assert r.stages[1].nfev > 0 and r.nfev == rec.nfev


@pytest.mark.parametrize("name", STAGES)
def test_run_budget_cuts_exactly(name):
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm(name).run(problem, x0=[0.9, 0.9, -0.9], seed=0, stopping=Stopping(max_evals=13))
    assert r.nfev == rec.nfev == 13 and r.stop_reason == "budget"


@pytest.mark.parametrize("name", ["bobyqa", "newuoa", "sbplx"])
def test_first_step_is_a_fraction_of_the_box(name):
    problem, rec = make_sphere(with_gradient=False)
    x0 = np.array([0.0, 0.0, 0.0])
    optframe.make_algorithm(f"{name}(step=0.05, maxeval=3)").run(
        problem, x0=x0, seed=0, stopping=Stopping(max_evals=50)
    )
    moves = np.abs(rec.all_points[1:] - x0).max(axis=1)
    assert np.allclose(moves, 0.05 * 2.0)  # a twentieth of the range [-1, 1] (NLopt's own start would be tiny)


def test_powell_is_tighter_than_the_peer():
    p = optframe.make_problem("hedar:rosenbrock(n=2)")
    ours = optframe.make_algorithm("powell").run(p, x0=[-1.2, 1.0], stopping=Stopping(max_evals=5000))
    peer = optframe.make_algorithm("scipy:powell").run(p, x0=[-1.2, 1.0], stopping=Stopping(max_evals=5000))
    assert ours.fun < 1e-12 < peer.fun
