"""Levenberg-Marquardt (``lm``) and the counted residual path ``Evaluator.residuals``."""

from __future__ import annotations

import math

import numpy as np
import pytest

import optframe
from optframe import Evaluator, Problem, Stopping
from optframe.errors import BudgetExhausted, OutOfBoundsError, ParameterError
from optframe.ik import IKProblem, get_robot, make_target


class Rosenbrock(Problem):
    """f = r1^2 + r2^2 with r = (10 (x2 - x1^2), 1 - x1); minimum 0 at (1, 1)."""

    def __init__(self, lower=-5.0, upper=5.0):
        super().__init__(lower, upper, n=2, name="rosenbrock-ls", f_star=0.0)

    def _residuals(self, X):
        return np.column_stack([10 * (X[:, 1] - X[:, 0] ** 2), 1 - X[:, 0]])

    def _residual_jacobian(self, X):
        J = np.zeros((X.shape[0], 2, 2))
        J[:, 0, 0], J[:, 0, 1], J[:, 1, 0] = -20 * X[:, 0], 10.0, -1.0
        return J

    def _evaluate(self, X):
        return (self._residuals(X) ** 2).sum(axis=1)


class NoResiduals(Problem):
    def __init__(self):
        super().__init__(-1.0, 1.0, n=2, name="plain")

    def _evaluate(self, X):
        return (X**2).sum(axis=1)

    def judge(self, x, fun, atol=1e-6):
        return fun <= atol


def test_evaluator_residuals_counts_and_records_best():
    ev = Evaluator(Rosenbrock())
    r, J = ev.residuals(np.array([0.5, 0.5]))
    np.testing.assert_allclose(r, [2.5, 0.5])
    np.testing.assert_allclose(J, [[-10.0, 10.0], [-1.0, 0.0]])
    assert (ev.nfev, ev.njev) == (1, 1)
    assert ev.best_f == pytest.approx(6.5)
    np.testing.assert_allclose(ev.best_x, [0.5, 0.5])


def test_evaluator_residuals_budget_bounds_and_capability():
    ev = Evaluator(Rosenbrock(), max_evals=1)
    ev.residuals(np.zeros(2))
    with pytest.raises(BudgetExhausted):
        ev.residuals(np.zeros(2))
    with pytest.raises(OutOfBoundsError):
        Evaluator(Rosenbrock()).residuals(np.array([6.0, 0.0]))
    with pytest.raises(TypeError, match="no residuals"):
        Evaluator(NoResiduals()).residuals(np.zeros(2))


def test_lm_solves_rosenbrock_least_squares():
    res = optframe.minimize(Rosenbrock(), method="lm", x0=[-1.2, 1.0], seed=0, max_evals=500)
    assert res.success and res.stop_reason in ("gtol", "xtol", "converged")
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-10)
    assert res.nfev == res.njev  # one counted residual call per trial point


def test_lm_respects_bounds_by_projection():
    res = optframe.minimize(Rosenbrock(lower=-5.0, upper=0.5), method="lm", x0=[-1.2, 0.4], seed=0, max_evals=500)
    assert np.all(res.x <= 0.5 + 1e-15)
    assert res.x[0] == pytest.approx(0.5)  # the constrained minimiser sits on the bound x1 = 0.5
    assert res.x[1] == pytest.approx(0.25, abs=1e-6)


def test_lm_without_residuals_uses_a_quasi_newton_model():
    res = optframe.minimize(NoResiduals(), method="lm", x0=[0.5, -0.7], max_evals=500)
    assert res.success and np.abs(res.x).max() < 1e-6
    assert res.njev >= 2  # value_and_grad calls (finite differences, counted)


def test_lm_params_validated():
    with pytest.raises(ParameterError):
        optframe.make_algorithm("lm(down=2.0)")
    chain = optframe.make_algorithm("lm(mu0=0.01, max_iter=50)")
    assert chain.spec == "lm(max_iter=50, mu0=0.01)"


@pytest.mark.parametrize("orientation", ["paper", "frame"])
def test_lm_on_ik_problem_reaches_the_true_tolerances(orientation):
    arm = get_robot("puma560")
    q = np.radians([15, 25, 35, 45, 55, 65])
    p = IKProblem(arm, make_target(joints=q, arm=arm), orientation=orientation)
    res = optframe.make_algorithm("lm").run(p, x0=q + 0.1, seed=0, stopping=Stopping(max_evals=500))
    err = p.errors(res.x)
    assert err.position < 1e-9
    # The paper's quartic orientation term flattens the least-squares problem near a solution.
    assert err.rotation < (1e-9 if orientation == "frame" else 1e-3)
    assert res.success == err.ok()


def test_lm_wraps_periodic_joints():
    """With released limits a revolute joint may cross +-pi: the target needs q1 near pi."""
    arm = get_robot("puma560")
    q = np.radians([179.0, 25, 35, 45, 55, 65])
    p = IKProblem(arm, make_target(joints=q, arm=arm), orientation="frame", release_limits=True)
    x0 = q.copy()
    x0[0] = math.radians(-178.0)  # 3 degrees away across the wrap
    res = optframe.make_algorithm("lm").run(p, x0=x0, seed=0, stopping=Stopping(max_evals=200))
    assert res.success
    assert res.x[0] == pytest.approx(q[0], abs=1e-8)


def test_em_then_lm_chain_runs_on_ik():
    arm = get_robot("general3r")
    q = np.radians([60, 70, 80])
    p = IKProblem(arm, make_target(joints=q, arm=arm), orientation="frame")
    res = optframe.make_algorithm("em(m=10, max_iter=20)>lm").run(p, seed=1, stopping=Stopping(max_evals=2000))
    assert len(res.stages) == 2 and res.stages[1].method.startswith("lm")
    assert np.isfinite(res.fun)


class NaNResiduals(Rosenbrock):
    def _residuals(self, X):
        r = super()._residuals(X)
        r[:, 0] = np.where(X[:, 0] > 0.5, np.nan, r[:, 0])
        return r


def test_evaluator_residuals_non_finite_ends_the_run():
    res = optframe.make_algorithm("lm").run(NaNResiduals(), x0=[0.9, 0.0], seed=0, stopping=Stopping(max_evals=50))
    assert res.stop_reason == "nonfinite"


def test_lm_ftol_zero_is_off_for_negative_objectives():
    res = optframe.minimize("hedar:trid(n=6)", method="lm", seed=0, max_evals=5000)
    assert res.fun == pytest.approx(-50.0, abs=1e-6)
