"""The conformance kit: checks a plugin package runs on its own algorithms and problems.

The same checks run on optframe's built-in plugins (``tests/test_conformance.py``). Each
check is a plain function that raises :class:`AssertionError` with a message naming the
plugin and what went wrong, so it works under pytest, unittest or a script::

    from optframe.testing import check_algorithm, check_problem

    def test_my_algorithm():
        check_algorithm("pso")            # a registered name, a spec, a class or an instance

    def test_my_problem():
        check_problem("lj:cluster(atoms=3)")   # a registry spec or a Problem

Algorithms are run on a shifted sphere whose calls are counted by wrapping the user function,
independently of the evaluator (the kit never trusts the counts it checks):

* every evaluated point lies inside the bounds, with analytic and finite-difference gradients;
* the budget holds (also a tiny one), and ``nfev``/``njev`` equal the independent counts;
* the same seed gives the identical run; a stochastic algorithm depends on its seed;
* it starts from a point and from a population;
* the result is well formed (a declared stop reason, a message, a decreasing trace) and
  ``success`` agrees with the known optimum.

Problems: the gradient agrees with fourth-order central differences, ``f(x_star) = f_star``
with ``x_star`` inside the bounds, a batch call equals row-by-row calls (values, gradients,
residuals), and the residuals' Jacobian agrees with differences when the problem has one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .algorithm import Algorithm
from .assemble import as_chain
from .problem import FunctionProblem, Problem
from .registry import make_problem
from .result import STOP_REASONS, Result, Stopping
from .stages import Chain

__all__ = [
    "ALGORITHM_CHECKS",
    "PROBLEM_CHECKS",
    "CountedSphere",
    "check_algorithm",
    "check_bounds_and_budget",
    "check_determinism",
    "check_gradient",
    "check_optimum",
    "check_problem",
    "check_residuals",
    "check_result_fields",
    "check_seed_sensitivity",
    "check_starts",
    "check_tiny_budget",
    "check_vectorised",
    "counted_sphere",
]

Method = str | type[Algorithm[Any]] | Algorithm[Any] | Chain

#: The sphere's minimiser (inside the box [-1, 1]^3, away from its centre and corners).
SHIFT = np.array([0.3, -0.2, 0.1])
BUDGET = 300
MAX_ITER = 200


# --------------------------------------------------------------------- counted problem
class CountedSphere:
    """A shifted sphere on ``[-1, 1]^3`` that records every point it is given.

    ``problem`` wraps the recorder's functions, so ``nfev`` and ``grad_calls`` count what the
    user's code really saw, whatever the evaluator reports.
    """

    def __init__(self, with_gradient: bool = True):
        self.points: list[np.ndarray] = []
        self.grad_calls = 0
        self.problem = FunctionProblem(
            self._fun,
            [(-1.0, 1.0)] * 3,
            jac=self._jac if with_gradient else None,
            vectorized=True,
            name="shifted_sphere",
            f_star=0.0,
            x_star=SHIFT,
        )

    def _fun(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        self.points.append(X.copy())
        return np.asarray(((X - SHIFT) ** 2).sum(axis=1))

    def _jac(self, X: np.ndarray) -> np.ndarray:
        self.grad_calls += np.atleast_2d(X).shape[0]
        return np.asarray(2.0 * (X - SHIFT))

    @property
    def nfev(self) -> int:
        return int(sum(len(p) for p in self.points))

    @property
    def all_points(self) -> np.ndarray:
        return np.concatenate(self.points) if self.points else np.empty((0, 3))


def counted_sphere(with_gradient: bool = True) -> CountedSphere:
    """A fresh :class:`CountedSphere`."""
    return CountedSphere(with_gradient)


def _chain(method: Method) -> Chain:
    if isinstance(method, type) and issubclass(method, Algorithm):
        return Chain([method()])
    return as_chain(method)


def _declared(chain: Chain, reason: str) -> bool:
    """Whether ``reason`` is global or declared by the class of a stage of ``chain`` (or of the
    body of a composite stage such as a restart): the classes a run's last reason may come from.
    """
    if reason in STOP_REASONS:
        return True
    for stage in chain.stages:
        body = getattr(stage, "body", None)
        if reason in type(stage).declared_stop_reasons or (isinstance(body, Chain) and _declared(body, reason)):
            return True
    return False


def _run(
    method: Method, seed: int, *, with_gradient: bool = True, budget: int = BUDGET, x0: Any = None
) -> tuple[Result, CountedSphere]:
    sphere = counted_sphere(with_gradient)
    result = _chain(method).run(
        sphere.problem, x0=x0, seed=seed, stopping=Stopping(max_evals=budget, max_iter=MAX_ITER)
    )
    return result, sphere


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise AssertionError(message)


# --------------------------------------------------------------------- algorithm checks
def check_bounds_and_budget(method: Method, *, budget: int = BUDGET) -> None:
    """Every point inside the bounds, the budget kept, ``nfev``/``njev`` equal to the true
    counts, with an analytic gradient and with the evaluator's finite differences.
    """
    for with_gradient in (True, False):
        result, sphere = _run(method, seed=1, with_gradient=with_gradient, budget=budget)
        who = f"{result.method} ({'analytic' if with_gradient else 'finite-difference'} gradient)"
        pts = sphere.all_points
        _check(pts.size > 0, f"{who} evaluated nothing")
        _check(bool(np.all(pts >= -1.0) and np.all(pts <= 1.0)), f"{who} evaluated outside the bounds")
        _check(sphere.nfev <= budget, f"{who} exceeded the budget: {sphere.nfev} > {budget}")
        _check(result.nfev == sphere.nfev, f"{who}: nfev = {result.nfev}, but the function saw {sphere.nfev} points")
        if with_gradient:
            _check(
                result.njev == sphere.grad_calls,
                f"{who}: njev = {result.njev}, but the gradient saw {sphere.grad_calls} points",
            )


def check_tiny_budget(method: Method, *, budget: int = 7) -> None:
    """A budget smaller than one iteration is still exact."""
    result, sphere = _run(method, seed=2, budget=budget)
    _check(
        sphere.nfev <= budget and result.nfev == sphere.nfev,
        f"{result.method} with max_evals={budget}: the function saw {sphere.nfev} points, nfev = {result.nfev}",
    )


def check_determinism(method: Method, *, seed: int = 3) -> None:
    """The same seed gives the identical run: the same points, result and counts."""
    a, sa = _run(method, seed=seed)
    b, sb = _run(method, seed=seed)
    same = (
        np.array_equal(a.x, b.x)
        and (a.fun, a.nfev, a.njev, a.nit, a.stop_reason) == (b.fun, b.nfev, b.njev, b.nit, b.stop_reason)
        and np.array_equal(sa.all_points, sb.all_points)
    )
    _check(same, f"{a.method}: two runs with seed {seed} differ")


def check_seed_sensitivity(method: Method, *, seeds: tuple[int, int] = (3, 4)) -> None:
    """A stochastic algorithm (``stochastic = True``) evaluates other points under another seed."""
    chain = _chain(method)
    if not chain.stochastic:
        return
    _, sa = _run(chain, seed=seeds[0])
    b, sb = _run(chain, seed=seeds[1])
    n = min(len(sa.all_points), len(sb.all_points))
    _check(
        not np.array_equal(sa.all_points[:n], sb.all_points[:n]),
        f"{b.method} is marked stochastic but ignores its seed (seeds {seeds})",
    )


def check_starts(method: Method) -> None:
    """It starts from a point and from a population, inside the bounds and the budget."""
    population = np.random.default_rng(0).uniform(-1, 1, (6, 3))
    for x0 in (np.array([0.9, 0.9, 0.9]), population):
        result, sphere = _run(method, seed=6, x0=x0)
        what = "a point" if x0.ndim == 1 else "a population"
        pts = sphere.all_points
        _check(bool(np.all(pts >= -1.0) and np.all(pts <= 1.0)), f"{result.method} from {what} left the bounds")
        _check(
            result.nfev == sphere.nfev <= BUDGET,
            f"{result.method} from {what}: nfev = {result.nfev}, "
            f"the function saw {sphere.nfev} points (budget {BUDGET})",
        )
        _check(bool(np.isfinite(result.fun)), f"{result.method} from {what}: fun = {result.fun}")


def check_result_fields(method: Method) -> None:
    """A declared stop reason, a message, a decreasing trace ending at ``fun``, and ``success``
    that agrees with the known optimum (``|fun - f_star| <= 1e-6``).
    """
    result, _ = _run(method, seed=7)
    who = result.method
    _check(_declared(_chain(method), result.stop_reason), f"{who}: undeclared stop reason {result.stop_reason!r}")
    _check(bool(result.message), f"{who}: empty message")
    _check(result.time >= 0, f"{who}: negative time")
    _check(result.trace.ndim == 2 and result.trace.shape[1] == 2, f"{who}: trace shape {result.trace.shape}")
    if len(result.trace):
        _check(result.trace[-1, 1] == result.fun, f"{who}: the trace ends at {result.trace[-1, 1]}, not fun")
        _check(bool(np.all(np.diff(result.trace[:, 1]) < 0)), f"{who}: the trace is not strictly decreasing")
    _check(isinstance(result.success, bool), f"{who}: success is {type(result.success).__name__}")
    _check(result.success == (abs(result.fun) <= 1e-6), f"{who}: success = {result.success} at fun = {result.fun}")
    true_f = float(((result.x - SHIFT) ** 2).sum())
    _check(abs(result.fun - true_f) <= 1e-15, f"{who}: fun = {result.fun} but f(x) = {true_f}")


#: The algorithm checks by name (for pytest parametrisation).
ALGORITHM_CHECKS: dict[str, Callable[[Method], None]] = {
    "bounds_and_budget": check_bounds_and_budget,
    "tiny_budget": check_tiny_budget,
    "determinism": check_determinism,
    "seed_sensitivity": check_seed_sensitivity,
    "starts": check_starts,
    "result_fields": check_result_fields,
}


def check_algorithm(method: Method) -> None:
    """Every algorithm check on ``method`` (a registered name or spec, a class, an instance or a chain)."""
    for check in ALGORITHM_CHECKS.values():
        check(method)


# --------------------------------------------------------------------- problem checks
def _problem(problem: Problem | str) -> Problem:
    if isinstance(problem, str):
        return make_problem(problem)
    return problem


def _sample(problem: Problem, k: int, seed: int, margin: float) -> np.ndarray:
    """``k`` uniform points ``margin`` inside the box (a unit box around 0 where it is unbounded)."""
    lo = np.where(np.isfinite(problem.lower), problem.lower, np.minimum(-1.0, problem.upper - 2.0))
    hi = np.where(np.isfinite(problem.upper), problem.upper, np.maximum(1.0, lo + 2.0))
    return np.random.default_rng(seed).uniform(lo + margin, hi - margin, size=(k, problem.n))


def _differences(fun: Callable[[np.ndarray], Any], X: np.ndarray, h: float) -> np.ndarray:
    """Fourth-order central differences of ``fun`` (batch -> (k, ...)) at every row of ``X``:
    ``(f(x-2h) - 8f(x-h) + 8f(x+h) - f(x+2h)) / 12h``, error ``O(h^4)``; shape ``(k, ..., n)``.
    """
    k, n = X.shape
    E = h * np.eye(n)
    P = np.stack([X[:, None, :] + s * E for s in (2.0, 1.0, -1.0, -2.0)], axis=1)  # (k, 4, n, n)
    F = np.asarray(fun(P.reshape(-1, n)))
    F = F.reshape(k, 4, n, *F.shape[1:])
    D = (-F[:, 0] + 8.0 * F[:, 1] - 8.0 * F[:, 2] + F[:, 3]) / (12.0 * h)  # (k, n, ...)
    derivative: np.ndarray = np.moveaxis(D, 1, -1)
    return derivative


def check_gradient(
    problem: Problem | str,
    *,
    points: np.ndarray | None = None,
    k: int = 50,
    seed: int = 7,
    h: float = 1e-4,
    rtol: float = 1e-6,
) -> None:
    """The analytic gradient agrees with central differences (skipped without one).

    ``points`` (rows inside the box, at least ``2 h`` from its faces) default to ``k`` uniform
    draws; pass your own to avoid points where the function is not smooth. The error is
    relative in the max norm, with a floor for the differences' rounding noise (about
    ``eps |f| / h``).
    """
    p = _problem(problem)
    if not p.has_gradient:
        return
    X = _sample(p, k, seed, 2 * h) if points is None else np.atleast_2d(np.asarray(points, dtype=float))
    G, D = np.atleast_2d(p.gradient(X)), _differences(p.evaluate, X, h)
    scale = np.abs(G).max(axis=1)
    noise = 100 * np.finfo(float).eps * (np.abs(np.atleast_1d(p.evaluate(X))) + 1.0) / h
    err = np.abs(G - D).max(axis=1)
    worst = int(np.argmax(err - rtol * scale - noise))
    _check(
        bool((err <= rtol * scale + noise).all()),
        f"{p.name}: the gradient differs from central differences at x = {X[worst].tolist()}: "
        f"max error {err[worst]:.3g} against |g| = {scale[worst]:.3g}",
    )


def check_optimum(problem: Problem | str, *, rtol: float = 1e-10) -> None:
    """``f(x_star) = f_star`` (absolutely or relatively within ``rtol``) with ``x_star`` inside
    the bounds (skipped when the problem declares no optimum).
    """
    p = _problem(problem)
    if p.f_star is None or p.x_star is None:
        return
    X = p.x_star
    _check(bool(((X >= p.lower) & (X <= p.upper)).all()), f"{p.name}: x_star lies outside the bounds")
    values = np.atleast_1d(p.evaluate(X))
    bad = np.abs(values - p.f_star) > rtol * max(1.0, abs(p.f_star))
    _check(not bad.any(), f"{p.name}: f(x_star) = {values[bad].tolist()} but f_star = {p.f_star!r}")


def check_vectorised(problem: Problem | str, *, k: int = 20, seed: int = 3, rtol: float = 1e-12) -> None:
    """A batch call equals row-by-row calls: values, gradients and residuals."""
    p = _problem(problem)
    X = _sample(p, k, seed, 0.0)
    pairs: list[tuple[str, Callable[[Any], Any]]] = [("values", p.evaluate)]
    if p.has_gradient:
        pairs.append(("gradients", p.gradient))
    if p.has_residuals:
        pairs.append(("residuals", p.residuals))
    for what, fun in pairs:
        batch, rows = np.asarray(fun(X)), np.array([fun(x) for x in X])
        _check(batch.shape == rows.shape, f"{p.name}: batch {what} have shape {batch.shape}, rows give {rows.shape}")
        _check(bool(np.allclose(batch, rows, rtol=rtol, atol=0.0)), f"{p.name}: batch {what} differ from row by row")


def check_residuals(problem: Problem | str, *, k: int = 10, seed: int = 5, h: float = 1e-5, rtol: float = 1e-6) -> None:
    """The residuals' Jacobian agrees with central differences (skipped without residuals)."""
    p = _problem(problem)
    if not p.has_residuals:
        return
    X = _sample(p, k, seed, 2 * h)
    J, D = np.asarray(p.residual_jacobian(X)), _differences(p.residuals, X, h)
    err = np.abs(J - D).max(axis=(1, 2))
    scale = np.abs(J).max(axis=(1, 2)) + 1.0
    _check(
        bool((err <= rtol * scale).all()),
        f"{p.name}: the residual Jacobian differs from central differences by {err.max():.3g}",
    )


#: The problem checks by name (for pytest parametrisation).
PROBLEM_CHECKS: dict[str, Callable[..., None]] = {
    "gradient": check_gradient,
    "optimum": check_optimum,
    "vectorised": check_vectorised,
    "residuals": check_residuals,
}


def check_problem(problem: Problem | str) -> None:
    """Every problem check on ``problem`` (a Problem or a registry spec)."""
    p = _problem(problem)
    for check in PROBLEM_CHECKS.values():
        check(p)
