"""The shared quasi-Newton loop and its three algorithms: MDFP (Steps 1-17, Table 2, Figs. 8-11),
DFP and BFGS (Wolfe line search, bounds by projection)."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.algorithm import Start
from optframe.algorithms.mdfp import MDFP
from optframe.algorithms.quasi_newton import (
    FixedStep,
    QuasiNewton,
    WolfeLineSearch,
    bfgs_update,
    dfp_update,
    max_feasible_step,
    start_point,
)
from optframe.result import Stopping

from support import SHIFT, make_sphere

#: Table 2 of the paper: EM's printed x(1) (4 decimals), MDFP's lambda and its number of steps.
TABLE2 = [
    ((1.3843, 2.5867), 0.1, 130),
    ((1.2745, 2.8634), 0.2, 70),
    ((1.2524, 2.7525), 0.3, 42),
    ((1.0923, 2.9118), 0.4, 28),
    ((1.1791, 2.8806), 0.5, 24),
    ((1.1484, 2.7962), 0.6, 18),
    ((0.9709, 3.1807), 0.7, 15),
    ((0.6474, 3.4850), 0.8, 12),
    ((1.4567, 2.6599), 0.9, 9),
    ((1.1880, 2.9396), 1.0, 5),
]
#: Table 2's EM column f(x(1)), 4 decimals.
TABLE2_EM_F = [0.3219, 0.1701, 0.1251, 0.0164, 0.0606, 0.0758, 0.1254, 0.4297, 0.3786, 0.1042]


def booth():
    return optframe.make_problem("hedar:booth")


def quadratic(A, b, lo=-10.0, hi=10.0):
    """``f = 1/2 x^T A x - b^T x`` with its gradient, on a box."""
    A, b = np.asarray(A, float), np.asarray(b, float)
    return optframe.FunctionProblem(
        lambda X: 0.5 * np.einsum("ki,ij,kj->k", X, A, X) - X @ b,
        [(lo, hi)] * len(b),
        jac=lambda X: X @ A - b,
        vectorized=True,
        name="quadratic",
        f_star=float(-0.5 * b @ np.linalg.solve(A, b)),
    )


# ----------------------------------------------------------------- updates
@pytest.mark.parametrize("update", [dfp_update, bfgs_update], ids=["dfp", "bfgs"])
def test_updates_satisfy_the_secant_equation_and_stay_positive_definite(update):
    rng = np.random.default_rng(0)
    H = np.eye(4)
    for _ in range(10):
        p, q = rng.normal(size=4), rng.normal(size=4)
        if p @ q <= 0:
            q = -q
        H = update(H, p, q)
        np.testing.assert_allclose(H @ q, p, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(H, H.T, atol=1e-12)
        assert np.linalg.eigvalsh(H).min() > 0


def test_dfp_update_is_eq13():
    rng = np.random.default_rng(1)
    H = np.eye(3) + 0.1 * np.ones((3, 3))
    p, q = rng.normal(size=3), rng.normal(size=3)
    expected = H + np.outer(p, p) / (p @ q) - H @ np.outer(q, q) @ H / (q @ H @ q)
    np.testing.assert_allclose(dfp_update(H, p, q), expected, rtol=1e-13)


# ----------------------------------------------------------------- Table 2
@pytest.mark.parametrize("x1, lam, steps", TABLE2, ids=[f"lambda={r[1]}" for r in TABLE2])
@pytest.mark.parametrize("faithful", [False, True], ids=["safeguards", "faithful"])
def test_table2_mdfp_takes_the_papers_number_of_steps(x1, lam, steps, faithful):
    result = optframe.make_algorithm(f"mdfp(step={lam}, faithful={faithful})").run(booth(), x0=x1, seed=0)
    assert result.stop_reason == "gtol"
    assert result.nit == steps
    assert result.nfev == result.njev == steps + 1  # Step 4 plus one f and g per step
    assert result.fun < 1e-10


@pytest.mark.parametrize("x1, lam, steps", TABLE2, ids=[f"lambda={r[1]}" for r in TABLE2])
def test_table2_step_counts_do_not_depend_on_the_printed_rounding(x1, lam, steps):
    """The table prints x(1) to 4 decimals; every point that rounds to it gives the same count."""
    rng = np.random.default_rng(int(lam * 10))
    for x in np.asarray(x1) + rng.uniform(-5e-5, 5e-5, (10, 2)):
        assert optframe.make_algorithm(f"mdfp(step={lam})").run(booth(), x0=x, seed=0).nit == steps


def test_table2_em_column_is_booth_at_the_printed_points():
    f = booth().evaluate(np.array([r[0] for r in TABLE2]))
    np.testing.assert_allclose(f, TABLE2_EM_F, atol=6e-4)


@pytest.mark.parametrize("lam", [round(0.1 * k, 1) for k in range(1, 11)])
def test_table2_full_em_mdfp_runs_reach_1e_10(lam):
    result = optframe.make_algorithm(f"em(m=10, max_iter=30)>mdfp(step={lam})").run(booth(), seed=int(lam * 10))
    em_stage, mdfp_stage = result.stages
    assert em_stage.nfev == 10 + 30 * 9
    assert mdfp_stage.stop_reason == "gtol" and result.fun < 1e-10


# ----------------------------------------------------------------- Figs. 8-11: the step size
@pytest.mark.parametrize("lam", [0.01, 0.1, 0.5, 1.2])
@pytest.mark.parametrize("name", ["hedar:booth", "hedar:sum_squares(n=5)", "hedar:matyas"])
def test_figs_8_11_mdfp_converges_for_the_papers_steps(name, lam):
    problem = optframe.make_problem(name)
    x0 = problem.x_star[0] + 0.5
    result = optframe.make_algorithm(f"mdfp(step={lam})").run(problem, x0=x0)
    assert result.stop_reason == "gtol" and result.success


@pytest.mark.parametrize("lam", [2.5, 3.0, 5.0])
@pytest.mark.parametrize("faithful", [False, True])
def test_figs_8_11_mdfp_does_not_converge_for_steps_above_2(lam, faithful):
    problem = booth()
    result = optframe.make_algorithm(f"mdfp(step={lam}, max_iter=500, faithful={faithful})").run(problem, x0=(1.2, 2.9))
    assert result.stop_reason in ("max_iter", "stalled", "nonfinite")
    assert result.stop_reason != "gtol"


def test_larger_steps_converge_faster_as_in_figs_8_11():
    steps = [
        optframe.make_algorithm(f"mdfp(step={lam})").run(booth(), x0=(1.2, 2.9)).nit for lam in (0.01, 0.1, 0.5, 1.0)
    ]
    assert steps == sorted(steps, reverse=True)


# ----------------------------------------------------------------- MDFP behaviour
def test_random_lambda_is_drawn_once_per_run_from_the_seed():
    problem = booth()
    a = optframe.make_algorithm("mdfp").run(problem, x0=(0.0, 0.0), seed=4)
    b = optframe.make_algorithm("mdfp").run(problem, x0=(0.0, 0.0), seed=4)
    c = optframe.make_algorithm("mdfp").run(problem, x0=(0.0, 0.0), seed=5)
    lam = float(a.message.split("lambda = ")[1].rstrip(")"))
    assert 0 < lam < 1 and a.nit == b.nit and a.message == b.message and a.message != c.message
    fixed = optframe.make_algorithm(f"mdfp(step={lam!r})").run(problem, x0=(0.0, 0.0), seed=0)
    assert abs(fixed.nit - a.nit) <= 1  # the message rounds lambda to 6 digits


def test_curvature_safeguard_skips_only_without_faithful():
    loop = QuasiNewton("dfp", FixedStep(0.5), gtol=1e-6, cap=10, curvature=True)
    H = np.eye(2)
    p, q = np.array([1.0, 0.0]), np.array([-1.0, 0.5])  # p^T q < 0: Eq. 14 fails
    same, used = loop._updated(H, p, q, identity=True)
    assert not used and same is H
    raw = QuasiNewton("dfp", FixedStep(0.5), gtol=1e-6, cap=10, curvature=False)
    changed, used = raw._updated(H, p, q, identity=True)
    assert used and not np.allclose(changed, H)


def test_projection_keeps_mdfp_inside_and_faithful_mode_stops_at_the_box():
    problem, rec = make_sphere()
    x0 = np.array([0.95, -0.95, 0.95])
    result = optframe.make_algorithm("mdfp(step=0.9)").run(problem, x0=x0)
    assert result.success
    assert np.all(rec.all_points >= -1) and np.all(rec.all_points <= 1)
    # the target (sphere shifted outside the box) forces a bound: projection or a clear stop
    shifted = optframe.FunctionProblem(
        lambda X: ((X - 2.0) ** 2).sum(1), [(-1, 1)] * 2, jac=lambda X: 2 * (X - 2.0), vectorized=True, f_star=2.0
    )
    r = optframe.make_algorithm("mdfp(step=0.5)").run(shifted, x0=(0.0, 0.0))
    assert r.stop_reason == "stalled" and "projected step is zero" in r.message and r.success
    r = optframe.make_algorithm("mdfp(step=0.9, faithful=True)").run(shifted, x0=(0.0, 0.0))
    assert r.stop_reason == "stalled" and "leaves the box" in r.message


def test_non_finite_direction_stops_with_a_clear_reason():
    linear = optframe.FunctionProblem(
        lambda X: X.sum(1), [(-1e6, 1e6)] * 2, jac=lambda X: np.ones_like(X), vectorized=True
    )
    r = optframe.make_algorithm("mdfp(step=0.5, faithful=True)").run(linear, x0=(0.0, 0.0))
    assert r.stop_reason == "nonfinite" and "not finite" in r.message  # p^T q = 0 in Step 13
    r = optframe.make_algorithm("mdfp(step=0.5, max_iter=100)").run(linear, x0=(0.0, 0.0))
    assert r.stop_reason == "max_iter" and "skipped" in r.message  # the safeguard skips every update


def test_iteration_cap_and_gtol_override():
    r = optframe.make_algorithm("mdfp(step=0.01, max_iter=20)").run(booth(), x0=(0.0, 0.0))
    assert r.stop_reason == "max_iter" and r.nit == 20
    r = optframe.make_algorithm("mdfp(step=0.5)").run(booth(), x0=(0.0, 0.0), stopping=Stopping(gtol=1e-2))
    assert r.stop_reason == "gtol"
    r = optframe.make_algorithm("mdfp(step=0.5)").run(booth(), x0=(0.0, 0.0), stopping=Stopping(max_iter=3))
    assert r.nit == 3


def test_no_cap_needs_a_budget():
    with pytest.raises(optframe.ParameterError):
        optframe.make_algorithm("mdfp(max_iter=None)").run(booth(), x0=(0.0, 0.0))
    r = optframe.make_algorithm("mdfp(max_iter=None, step=0.5)").run(
        booth(), x0=(0.0, 0.0), stopping=Stopping(max_evals=10)
    )
    assert r.stop_reason == "budget" and r.nfev == 10


def test_mdfp_with_finite_difference_gradients_counts_them():
    problem, rec = make_sphere(with_gradient=False)
    r = optframe.make_algorithm("mdfp(step=0.5)").run(problem, x0=(0.5, 0.5, 0.5))
    assert r.success and r.nfev == rec.nfev == (r.nit + 1) * (1 + 2 * 3)


# ----------------------------------------------------------------- DFP and BFGS
@pytest.mark.parametrize("method", ["bfgs", "dfp"])
@pytest.mark.parametrize("name", ["hedar:rosenbrock(n=2)", "hedar:beale", "hedar:trid(n=6)", "hedar:booth"])
def test_dfp_and_bfgs_converge(method, name):
    problem = optframe.make_problem(name)
    x0 = problem.x_star[0] + 0.3 * (problem.upper - problem.lower) / 20
    r = optframe.make_algorithm(method).run(problem, x0=x0)
    assert r.stop_reason == "gtol" and r.success, r.message


def test_bfgs_is_exact_on_a_quadratic_in_about_n_steps():
    A = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]])
    problem = quadratic(A, [1.0, -2.0, 0.5])
    r = optframe.make_algorithm("bfgs").run(problem, x0=(5.0, 5.0, 5.0))
    assert r.success and r.nit <= 8


@pytest.mark.parametrize("method", ["bfgs", "dfp"])
def test_bound_constrained_minimum_is_found_on_the_bound(method):
    problem, rec = make_sphere()
    far = optframe.FunctionProblem(
        lambda X: ((X - [2.0, -0.5, 3.0]) ** 2).sum(1),
        [(-1, 1)] * 3,
        jac=lambda X: 2 * (X - [2.0, -0.5, 3.0]),
        vectorized=True,
        f_star=5.0,
    )
    r = optframe.make_algorithm(method).run(far, x0=(0.0, 0.0, 0.0))
    assert r.stop_reason == "gtol", r.message
    np.testing.assert_allclose(r.x, [1.0, -0.5, 1.0], atol=1e-7)


def test_line_search_never_leaves_the_box_and_satisfies_wolfe():
    problem, rec = make_sphere()
    ev = optframe.Evaluator(problem)
    x = np.array([-0.9, 0.9, -0.9])
    f, g = ev.value_and_grad(x)
    d = -g
    y, fy, gy, p = WolfeLineSearch()(ev, x, f, g, d, None)
    np.testing.assert_array_equal(p, y - x)
    a = (y - x)[0] / d[0]
    assert fy <= f + 1e-4 * a * (g @ d)
    assert abs(gy @ d) <= 0.9 * abs(g @ d)
    assert np.all(rec.all_points >= -1) and np.all(rec.all_points <= 1)


def test_max_feasible_step():
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 2.0])
    assert max_feasible_step(np.array([0.0, 0.0]), np.array([1.0, -0.5]), lo, hi) == pytest.approx(1.0)
    assert max_feasible_step(np.array([0.0, 0.0]), np.array([0.0, 4.0]), lo, hi) == pytest.approx(0.5)
    assert max_feasible_step(np.array([0.0, 0.0]), np.zeros(2), lo, hi) == np.inf


def test_local_methods_start_at_the_box_centre_or_the_best_start_point():
    problem, _ = make_sphere()
    ev = optframe.Evaluator(problem)
    np.testing.assert_array_equal(start_point(ev, Start()), [0.0, 0.0, 0.0])
    P = np.array([[0.5, 0.5, 0.5], [0.3, -0.2, 0.1]])
    np.testing.assert_array_equal(start_point(ev, Start(P, np.array([1.0, 0.0]))), SHIFT)
    half = optframe.FunctionProblem(lambda X: X.sum(1), [(1.0, None), (-3.0, 5.0)], vectorized=True)
    np.testing.assert_array_equal(start_point(optframe.Evaluator(half), Start()), [1.0, 1.0])


@pytest.mark.parametrize("method", ["bfgs", "dfp", "mdfp(step=0.5)"])
def test_unbounded_problems_are_fine_for_local_methods(method):
    problem = optframe.FunctionProblem(
        lambda X: ((X - 3.0) ** 2).sum(1), [(None, None)] * 2, jac=lambda X: 2 * (X - 3.0), vectorized=True, f_star=0.0
    )
    assert optframe.make_algorithm(method).run(problem).success


def test_wolfe_parameters_are_validated():
    with pytest.raises(optframe.ParameterError):
        optframe.make_algorithm("bfgs(c1=0.5, c2=0.1)")
    with pytest.raises(optframe.ParameterError):
        optframe.make_algorithm("dfp(c2=1.0)")
    with pytest.raises(optframe.ParameterError):
        MDFP(step=0.0)
