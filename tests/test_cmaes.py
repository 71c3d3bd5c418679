"""optframe's own CMA-ES (``cmaes``, algorithms/cmaes.py).

The conformance kit runs on it here (and through the registry in test_conformance.py); these
tests add: the budget is exact and the box never left with the optimum in a corner (counted
independently), the same seed gives the same run, a start point is the initial mean, the
hand-over in a chain, and that it solves sphere, a rotated ellipsoid (condition 1e6) and
Rosenbrock in 10-D to 1e-8 within 1.5 times pycma's median evaluations on the same functions
and seeds (so a wrong constant or update fails: dropping the rank-mu or the rank-one update,
or a wrong d_sigma, costs 1.7-2.3x), the optional active weights learn the ellipsoid faster, and IPOP
(``cmaes*(grow=2)``) solves a shifted, rotated 10-D Rastrigin.
"""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe import Stopping, testing
from optframe.algorithm import Start
from optframe.errors import BudgetExhausted
from optframe.evaluator import Evaluator

from support import Recorder, check_budget_exact_and_box_never_left, corner_problem, corner_sphere

N = 10
_rng = np.random.default_rng(2016)
ROTATION, _ = np.linalg.qr(_rng.standard_normal((N, N)))
SHIFT = _rng.uniform(-3.0, 3.0, N)


@pytest.mark.parametrize("check", list(testing.ALGORITHM_CHECKS))
@pytest.mark.parametrize("spec", ["cmaes", "cmaes(active=True)", "cmaes(popsize=20)>bfgs", "cmaes*(grow=2)"])
def test_conformance(spec, check):
    testing.ALGORITHM_CHECKS[check](spec)


def _run(spec, problem, seed=1, budget=2000, x0=None, **stop):
    return optframe.make_algorithm(spec).run(problem, x0=x0, seed=seed, stopping=Stopping(max_evals=budget, **stop))


@pytest.mark.parametrize("spec", ["cmaes", "cmaes*(grow=2)"])
@pytest.mark.parametrize("budget", [1, 13, 500, 3001])
def test_budget_exact_and_box_never_left(spec, budget):
    check_budget_exact_and_box_never_left(spec, budget, restarted=spec != "cmaes")


def test_corner_optimum_reached_and_own_stop_rule():
    rec = Recorder(corner_sphere)
    result = _run("cmaes", corner_problem(rec), budget=100_000)
    assert result.nfev < 100_000 and result.stop_reason in ("ftol", "xtol", "stalled")
    assert result.fun < 1e-10


def test_same_seed_same_run_other_seed_other_run():
    runs = []
    for global_seed in (0, 123):
        np.random.seed(global_seed)  # numpy's global generator must not matter
        rec = Recorder(corner_sphere)
        result = _run("cmaes*(grow=2)", corner_problem(rec), seed=7, budget=3000)
        runs.append((rec.all_points, result.fun, result.nfev))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1:] == runs[1][1:]
    rec = Recorder(corner_sphere)
    _run("cmaes*(grow=2)", corner_problem(rec), seed=8, budget=3000)
    assert not np.array_equal(rec.all_points[:50], runs[0][0][:50])


def test_ipop_doubles_the_population():
    rec = Recorder(corner_sphere)
    _run("cmaes(tolfun=1e-3)*(grow=2)", corner_problem(rec), budget=3000)
    lam = 4 + int(3 * np.log(3))
    assert list(dict.fromkeys(len(p) for p in rec.points))[:3] == [lam, 2 * lam, 4 * lam]


def test_starts_from_the_given_point_and_a_populations_best():
    rec = Recorder(corner_sphere)
    x0 = np.array([-0.5, 0.25, 0.0])
    _run("cmaes(sigma0=1e-4)", corner_problem(rec), x0=x0, budget=7)
    assert np.abs(rec.all_points - x0).max() < 0.01  # the first generation is around x0
    from optframe.algorithms.cmaes import CMAES

    rec = Recorder(corner_sphere)
    population = np.array([[-0.9, -0.9, -0.9], [0.5, 0.5, 0.5], [-0.1, 0.2, 0.3]])
    ev = Evaluator(corner_problem(rec), max_evals=7)
    with pytest.raises(BudgetExhausted):
        CMAES(sigma0=1e-4).run(ev, Start(population, corner_sphere(population)), np.random.default_rng(0), Stopping())
    assert rec.nfev == 7 and np.abs(rec.all_points - population[1]).max() < 0.01


def test_hands_its_best_and_last_generation_on_in_a_chain():
    problem = optframe.make_problem("hedar:rosenbrock(n=5)")
    result = _run("cmaes(tolfun=1e-3)>bfgs", problem, budget=20000)
    first, second = result.stages
    assert first.stop_reason == "ftol" and second.nfev > 0 and result.fun <= first.fun


def test_iteration_cap_is_max_iter():
    result = _run("cmaes(max_iter=5)", optframe.make_problem("hedar:sphere(n=4)"), budget=10_000)
    assert result.stop_reason == "max_iter" and result.nit == 5 and result.nfev == 5 * (4 + int(3 * np.log(4)))


# --------------------------------------------------------------------- solving, against pycma
def _sphere(X):
    Z = X - SHIFT
    return (Z * Z).sum(axis=1)


def _ellipsoid(X):
    """Rotated ellipsoid, condition 1e6: the covariance must learn a full matrix."""
    Z = (X - SHIFT) @ ROTATION.T
    return (Z * Z) @ (1e6 ** (np.arange(N) / (N - 1)))


def _rosenbrock(X):
    Z = X - SHIFT + 1.0
    return (100 * (Z[:, 1:] - Z[:, :-1] ** 2) ** 2 + (1 - Z[:, :-1]) ** 2).sum(axis=1)


def _problem(f, name):
    return optframe.FunctionProblem(f, [(-5.0, 5.0)] * N, vectorized=True, name=name, f_star=0.0, x_star=SHIFT)


def _evals(spec, problem, seed):
    r = _run(spec, problem, seed=seed, budget=60_000, target=1e-8)
    return r.nfev if r.fun <= 1e-8 else np.inf


@pytest.mark.parametrize("f", [_sphere, _ellipsoid, _rosenbrock], ids=["sphere", "ellipsoid", "rosenbrock"])
def test_solves_like_pycma(f):
    pytest.importorskip("cma")
    problem = _problem(f, f.__name__)
    seeds = range(3)
    ours = [_evals("cmaes", problem, s) for s in seeds]
    theirs = [_evals("cma", problem, s) for s in seeds]
    # Rosenbrock: a run may end at its local minimum near (-1, 1, ..., 1) (pycma's too, seed 2),
    # so the medians are compared (a failed run counts as infinitely many evaluations)
    assert np.isfinite(np.median(theirs)), theirs
    assert sum(np.isfinite(ours)) >= (2 if f is _rosenbrock else 3), ours
    # 1.5x: measured 0.92 (sphere), 1.16 (ellipsoid), 1.25 (Rosenbrock); without the rank-mu
    # update the ellipsoid takes 1.7x, without rank one 2.3x, with d_sigma tripled the sphere 2x
    assert np.median(ours) <= 1.5 * np.median(theirs), (ours, theirs)


def test_active_weights_learn_the_ellipsoid_faster():
    """Active CMA (negative weights, Eqs. 46, 53): measured 4,330 against 5,980 evaluations (median, 5 seeds)."""
    problem = _problem(_ellipsoid, "ellipsoid")
    active = [_evals("cmaes(active=True)", problem, s) for s in range(3)]
    positive = [_evals("cmaes", problem, s) for s in range(3)]
    assert np.isfinite(active).all() and np.median(active) <= 0.85 * np.median(positive), (active, positive)


def test_ipop_solves_rotated_shifted_rastrigin():
    def rastrigin(X):
        Z = (X - SHIFT) @ ROTATION.T
        return 10 * N + (Z * Z - 10 * np.cos(2 * np.pi * Z)).sum(axis=1)

    problem = optframe.FunctionProblem(
        rastrigin, [(-5.12, 5.12)] * N, vectorized=True, name="rastrigin", f_star=0.0, x_star=SHIFT
    )
    solved = [_run("cmaes*(grow=2)", problem, seed=s, budget=100_000, target=1e-6).fun <= 1e-6 for s in range(5)]
    assert sum(solved) >= 3, solved
