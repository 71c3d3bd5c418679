"""EM (Birbil & Fang 2003; Yin, Wang & Wei 2011, Eqs. 5-8): the equations against the paper's
pseudo-code, the move's feasibility, the population hand-over, the stage target and the
local search."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.algorithm import Start
from optframe.algorithms.em import EM, best_first, charges, iterate, local_search, total_force
from optframe.result import Stopping

from support import SHIFT, make_sphere


def booth(X):
    return (X[:, 0] + 2 * X[:, 1] - 7) ** 2 + (2 * X[:, 0] + X[:, 1] - 5) ** 2


def booth_problem():
    return optframe.FunctionProblem(booth, [(-10, 10)] * 2, vectorized=True, name="booth", f_star=0.0, x_star=[1, 3])


def run_em(problem, seed=0, x0=None, stopping=None, **params):
    ev = optframe.Evaluator(problem)
    out = EM(**params).run(
        ev, Start.of(x0, problem.lower, problem.upper), np.random.default_rng(seed), stopping or Stopping()
    )
    return ev, out


# ----------------------------------------------------------------- Eq. 6: charges
def test_charges_follow_eq6():
    f = np.array([3.0, 1.0, 2.0, 5.0])
    n = 3
    expected = np.exp(-n * (f - 1.0) / np.sum(f - 1.0))
    np.testing.assert_allclose(charges(f, n), expected, rtol=1e-15)
    assert charges(f, n)[1] == 1.0  # the best point has the largest charge, 1


def test_charges_of_equal_values_are_one_and_infinite_values_get_none():
    np.testing.assert_array_equal(charges(np.full(4, 2.5), 2), np.ones(4))
    np.testing.assert_array_equal(charges(np.full(3, np.inf), 2), np.ones(3))
    q = charges(np.array([1.0, np.inf, 2.0]), 2)
    assert q[1] == 0.0
    np.testing.assert_allclose(q[[0, 2]], [1.0, np.exp(-2.0)])


# ----------------------------------------------------------------- Eq. 7: forces
def reference_force(X, f, q):
    """The paper's Sec. 2.3 pseudo-code, a literal double loop."""
    m = len(X)
    F = np.zeros_like(X)
    for i in range(m):
        for j in range(m):
            if i == j:
                continue
            d = X[j] - X[i]
            Fij = d * q[i] * q[j] / (d @ d)
            F[i] += Fij if f[j] < f[i] else -Fij
    return F


@pytest.mark.parametrize("seed", range(5))
def test_total_force_matches_the_papers_double_loop(seed):
    rng = np.random.default_rng(seed)
    m, n = 7, 3
    X = rng.uniform(-2, 2, (m, n))
    f = rng.normal(size=m)
    f[3] = f[5]  # a tie: Eq. 7's "others" branch, repulsion
    q = charges(f, n)
    np.testing.assert_allclose(total_force(X, f, q), reference_force(X, f, q), rtol=1e-12, atol=1e-15)


def test_coincident_points_exert_no_force():
    X = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    f = np.array([1.0, 2.0, 3.0])
    F = total_force(X, f, charges(f, 2))
    assert np.all(np.isfinite(F))
    # point 2 is attracted by both (coincident) better points, towards -x
    assert F[2, 0] < 0 and F[2, 1] == 0


# ----------------------------------------------------------------- Eq. 8: move
def reference_move(X, F, best, lam, lower, upper):
    """The paper's Sec. 2.4 pseudo-code with the given lambda per point."""
    Y = X.copy()
    for i in range(len(X)):
        if i == best:
            continue
        u = F[i] / np.linalg.norm(F[i])
        for k in range(X.shape[1]):
            if u[k] > 0:
                Y[i, k] = X[i, k] + lam[i] * u[k] * (upper[k] - X[i, k])
            else:
                Y[i, k] = X[i, k] + lam[i] * u[k] * (X[i, k] - lower[k])
    return Y


@pytest.mark.parametrize("seed", range(5))
def test_move_matches_eq8_keeps_the_box_and_the_best_point(seed):
    rng = np.random.default_rng(seed)
    problem = booth_problem()
    ev = optframe.Evaluator(problem)
    X = rng.uniform(-10, 10, (8, 2))
    X[3] = [10.0, -10.0]  # a corner: R_NG is zero in two directions
    f = booth(X)
    best_first(X, f)
    assert f[0] == f.min()
    F = total_force(X, f, charges(f, 2))
    lam = np.random.default_rng(99).random(8)
    expected = reference_move(X, F, 0, lam, problem.lower, problem.upper)
    f_new = f.copy()
    Y = iterate(ev, X.copy(), f_new, np.random.default_rng(99))  # draws the same lambdas
    order = np.lexsort(expected.T)
    np.testing.assert_allclose(Y[np.lexsort(Y.T)], expected[order], rtol=1e-13, atol=1e-12)
    assert any(np.array_equal(y, X[0]) for y in Y)  # the best point did not move
    assert f_new[0] == f_new.min()  # and the population is best first again
    assert np.all(Y >= -10) and np.all(Y <= 10)
    np.testing.assert_allclose(f_new, booth(Y))
    assert ev.nfev == 7  # every point but the best is evaluated once


def test_a_point_without_force_stays_and_is_not_evaluated():
    def walled(X):  # +inf left of x = 0: such a point has charge 0 (Eq. 6), so no force (Eq. 7)
        return np.where(X[:, 0] < 0, np.inf, booth(X))

    ev = optframe.Evaluator(optframe.FunctionProblem(walled, [(-10, 10)] * 2, vectorized=True))
    X = np.array([[1.0, 3.0], [-5.0, 1.0], [2.0, 2.0]])
    f = walled(X)
    Y = iterate(ev, X.copy(), f, np.random.default_rng(0))
    assert ev.nfev == 1  # only row 2 moves
    np.testing.assert_array_equal(Y[:2], X[:2])
    assert f[1] == np.inf and f[2] == walled(Y[2:])[0]


# ----------------------------------------------------------------- whole runs
def test_run_counts_hands_over_the_population_and_improves():
    problem = booth_problem()
    ev, out = run_em(problem, seed=1, m=10, max_iter=30)
    assert out.stop_reason == "max_iter"
    assert ev.nfev == 10 + 30 * 9 and ev.nit == 30
    assert out.population.shape == (10, 2) and out.population_f.shape == (10,)
    np.testing.assert_allclose(out.population_f, booth(out.population))
    assert out.population_f.min() == ev.best_f
    assert ev.best_f < 1.0  # 280 evaluations of EM on Booth get close (paper's Table 2: 0.02-0.43)


def test_default_iterations_are_25n():
    problem = booth_problem()
    ev, out = run_em(problem, m=4, max_iter=None)
    assert ev.nit == 25 * 2
    ev, out = run_em(problem, m=4, max_iter=None, stopping=Stopping(max_iter=7))
    assert ev.nit == 7


def test_stage_target_ends_em_but_not_the_chain():
    problem = booth_problem()
    result = optframe.make_algorithm("em(m=10, max_iter=200, target=0.5)>mdfp(step=0.5)").run(problem, seed=3)
    em_stage, mdfp_stage = result.stages
    assert em_stage.stop_reason == "target" and em_stage.fun <= 0.5 and em_stage.nit < 200
    assert mdfp_stage.stop_reason == "gtol" and result.fun < 1e-10


def test_start_population_is_used_and_known_values_are_not_re_evaluated():
    problem = booth_problem()
    given = np.array([[1.0, 3.0], [0.0, 0.0], [5.0, 5.0]])
    ev = optframe.Evaluator(problem)
    start = Start(given, booth(given))
    out = EM(m=5, max_iter=1).run(ev, start, np.random.default_rng(0), Stopping())
    assert ev.nfev == 2 + 4  # two new points, then one move of the 4 non-best points
    np.testing.assert_array_equal(out.population[0], [1.0, 3.0])  # the optimum is best and stays
    assert out.population_f[0] == 0.0


def test_more_start_points_than_m_keeps_the_best_m():
    problem = booth_problem()
    rng = np.random.default_rng(5)
    given = rng.uniform(-10, 10, (20, 2))
    values = booth(given)
    ev = optframe.Evaluator(problem)
    out = EM(m=4, max_iter=1).run(ev, Start(given, values), rng, Stopping())
    assert ev.nfev == 3
    assert out.population_f.min() <= np.sort(values)[0]


def test_same_seed_same_run_and_seeds_differ():
    problem = booth_problem()
    a = run_em(problem, seed=11)[1]
    b = run_em(problem, seed=11)[1]
    c = run_em(problem, seed=12)[1]
    np.testing.assert_array_equal(a.population, b.population)
    assert not np.array_equal(a.population, c.population)


def test_budget_cuts_em_exactly():
    problem, rec = make_sphere()
    result = optframe.make_algorithm("em(m=10, max_iter=30)").run(problem, seed=0, stopping=Stopping(max_evals=55))
    assert result.stop_reason == "budget" and result.nfev == rec.nfev == 55


def test_infinite_values_do_not_break_em():
    def walled(X):
        f = ((X - 0.5) ** 2).sum(axis=1)
        return np.where(X[:, 0] < -0.5, np.inf, f)

    problem = optframe.FunctionProblem(walled, [(-1, 1)] * 2, vectorized=True, f_star=0.0)
    result = optframe.make_algorithm("em(m=10, max_iter=40)").run(problem, seed=2)
    assert np.isfinite(result.fun) and result.x[0] >= -0.5


def test_one_dimensional_and_two_points():
    problem = optframe.FunctionProblem(lambda X: (X[:, 0] - 0.3) ** 2, [(-1, 1)], vectorized=True, f_star=0.0)
    result = optframe.make_algorithm("em(m=2, max_iter=50)").run(problem, seed=0)
    assert result.nfev == 2 + 50 and np.isfinite(result.fun)


# ----------------------------------------------------------------- local search
def test_local_search_only_improves_stays_in_the_box_and_counts():
    problem, rec = make_sphere()
    ev = optframe.Evaluator(problem)
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (6, 3))
    X[0] = 1.0  # at the upper corner: upward trials are projected
    f = ev.batch(X)
    before = f.copy()
    n0 = ev.nfev
    local_search(ev, X, f, rng, length=0.05, lsiter=4, all_points=True)
    assert np.all(f <= before) and np.any(f < before)
    np.testing.assert_allclose(f, ((X - SHIFT) ** 2).sum(axis=1))
    assert 0 < ev.nfev - n0 <= 6 * 3 * 4
    pts = rec.all_points
    assert np.all(pts >= -1) and np.all(pts <= 1)


def test_local_search_on_the_best_point_only():
    problem, rec = make_sphere()
    ev = optframe.Evaluator(problem)
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (6, 3))
    f = ev.batch(X)
    rest = np.delete(np.arange(6), f.argmin())
    X_rest = X[rest].copy()
    local_search(ev, X, f, rng, length=0.05, lsiter=4, all_points=False)
    np.testing.assert_array_equal(X[rest], X_rest)
    assert 6 < ev.nfev <= 6 + 3 * 4


def test_em_with_local_search_runs_and_beats_no_local_search_on_average():
    problem = booth_problem()
    plain = [run_em(problem, seed=s, m=10, max_iter=20)[0].best_f for s in range(10)]
    with_ls = [
        run_em(problem, seed=s, m=10, max_iter=20, local_search="all", delta=0.01, lsiter=5)[0].best_f
        for s in range(10)
    ]
    assert np.mean(with_ls) < np.mean(plain)


def test_parameters_are_validated():
    with pytest.raises(optframe.ParameterError):
        EM(m=1)
    with pytest.raises(optframe.ParameterError):
        EM(local_search="some")
    with pytest.raises(optframe.ParameterError):
        EM(delta=0.0)


def test_em_needs_finite_bounds():
    problem = optframe.FunctionProblem(lambda X: (X**2).sum(1), [(-1, None)], vectorized=True)
    with pytest.raises(optframe.BoundsError):
        optframe.make_algorithm("em").run(problem, seed=0)


def test_charges_stay_finite_on_a_plateau_with_a_denormal_spread():
    from optframe.algorithms.em import charges

    f = np.zeros(10)
    f[3] = 5e-324  # the smallest denormal: -n / total would overflow to -inf and 0 * -inf is NaN
    q = charges(f, 2)
    assert np.all(np.isfinite(q)) and q.max() == 1.0
