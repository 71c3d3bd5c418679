"""The problem contract: a stateless, vectorised definition of a bounded minimisation problem.

A subclass implements :meth:`Problem._evaluate` on a batch ``X`` of shape ``(k, n)`` and, where
it can, :meth:`Problem._gradient` (and optionally residuals and their Jacobian). The public
methods accept a single point ``(n,)`` or a batch ``(k, n)``, check the shape once and call the
batch implementation, so a scalar call is a thin view on the batch call.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

import numpy as np

from .bounds import check_bounds, parse_bounds
from .errors import ObjectiveError, ShapeError, format_point

#: Default absolute tolerance of the success judge: ``|f - f_star| <= SUCCESS_ATOL``.
SUCCESS_ATOL = 1e-6


class Problem(abc.ABC):
    """A bounded minimisation problem ``min f(x)`` s.t. ``lower <= x <= upper``.

    Parameters
    ----------
    lower, upper : array_like
        Bounds, scalars or arrays of shape ``(n,)``; infinite values mean unbounded.
    n : int, optional
        Dimension; inferred from the bounds when they are arrays.
    name : str
        Name used in messages, tables and the registry.
    f_star : float, optional
        Known global minimum value (exact, not a rounded printed value).
    x_star : array_like, optional
        Known global minimisers, shape ``(p, n)`` (or ``(n,)`` for one).
    """

    def __init__(
        self,
        lower: Any,
        upper: Any,
        *,
        n: int | None = None,
        name: str = "problem",
        f_star: float | None = None,
        x_star: Any = None,
    ):
        self.name = name
        self.lower, self.upper = check_bounds(lower, upper, n, name=name)
        self.n = self.lower.size
        self.f_star = None if f_star is None else float(f_star)
        self.x_star = None if x_star is None else self._as_batch(np.asarray(x_star, dtype=float), "x_star")

    # ----------------------------------------------------------------- to implement
    @abc.abstractmethod
    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values ``(k,)`` for a batch ``X`` of shape ``(k, n)`` (already checked)."""

    # The optional capabilities below raise NotImplementedError unless a subclass provides
    # them; callers ask ``has_gradient`` / ``has_residuals`` first.

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        """Analytic gradients ``(k, n)``; override to provide one (``has_gradient`` then is True)."""
        raise NotImplementedError(f"{self.name} has no analytic gradient")

    def _value_and_gradient(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and gradients together; override when they share work (e.g. kinematics)."""
        return self._evaluate(X), self._gradient(X)

    def _residuals(self, X: np.ndarray) -> np.ndarray:
        """Residuals ``(k, m)`` with ``f = sum(r**2)``-like structure; optional."""
        raise NotImplementedError(f"{self.name} has no residuals")

    def _residual_jacobian(self, X: np.ndarray) -> np.ndarray:
        """Jacobian of the residuals, ``(k, m, n)``; optional."""
        raise NotImplementedError(f"{self.name} has no residual Jacobian")

    # ----------------------------------------------------------------- capabilities
    @property
    def has_gradient(self) -> bool:
        return type(self)._gradient is not Problem._gradient

    @property
    def has_residuals(self) -> bool:
        return type(self)._residuals is not Problem._residuals

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lower, self.upper

    @property
    def has_finite_bounds(self) -> bool:
        return bool(np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper)))

    # ----------------------------------------------------------------- public calls
    def evaluate(self, X: Any) -> np.ndarray | float:
        """``f`` at a point ``(n,)`` (returns a float) or a batch ``(k, n)`` (returns ``(k,)``)."""
        X, single = self._checked(X)
        values = self._evaluate(X)
        return float(values[0]) if single else values

    __call__ = evaluate

    def gradient(self, X: Any) -> np.ndarray:
        """Gradient at a point ``(n,)`` -> ``(n,)``, or at a batch ``(k, n)`` -> ``(k, n)``."""
        X, single = self._checked(X)
        G = self._gradient(X)
        return G[0] if single else G

    def value_and_gradient(self, X: Any) -> tuple[Any, np.ndarray]:
        X, single = self._checked(X)
        f, G = self._value_and_gradient(X)
        return (float(f[0]), G[0]) if single else (f, G)

    def residuals(self, X: Any) -> np.ndarray:
        X, single = self._checked(X)
        R = self._residuals(X)
        return R[0] if single else R

    def residual_jacobian(self, X: Any) -> np.ndarray:
        X, single = self._checked(X)
        J = self._residual_jacobian(X)
        return J[0] if single else J

    # ----------------------------------------------------------------- judging
    def judge(self, x: np.ndarray, fun: float, atol: float = SUCCESS_ATOL) -> bool | None:
        """Whether ``x`` solves the problem: ``|fun - f_star| <= atol`` (None when f* is unknown).

        Problems with their own notion of a solution (inverse kinematics judges position and
        orientation errors separately) override this.
        """
        if self.f_star is None:
            return None
        return bool(abs(fun - self.f_star) <= atol)

    def describe(self) -> dict[str, Any]:
        """Metadata as plain data (for tables and the CLI)."""
        return {
            "name": self.name,
            "n": self.n,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "f_star": self.f_star,
            "has_gradient": self.has_gradient,
            "has_residuals": self.has_residuals,
        }

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} n={self.n}>"

    # ----------------------------------------------------------------- helpers
    def _checked(self, X: Any) -> tuple[np.ndarray, bool]:
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            return self._as_batch(X, "x"), True
        return self._as_batch(X, "X"), False

    def _as_batch(self, X: np.ndarray, what: str) -> np.ndarray:
        if X.ndim == 1 and X.shape[0] == self.n:
            return X[None, :]
        if X.ndim == 2 and X.shape[1] == self.n:
            return X
        raise ShapeError(f"{self.name}: {what} has shape {X.shape}, expected ({self.n},) or (k, {self.n})")


class FunctionProblem(Problem):
    """Adapts a plain callable with bounds into a :class:`Problem`.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> float`` for ``x`` of shape ``(n,)``, or, with ``vectorized=True``,
        ``fun(X) -> (k,)`` for ``X`` of shape ``(k, n)``. With ``jac=True`` it returns
        ``(f, g)`` instead, as in :func:`scipy.optimize.minimize`.
    bounds : sequence of (min, max) pairs or ``scipy.optimize.Bounds``
    jac : callable or bool, optional
        Gradient ``jac(x) -> (n,)`` (``jac(X) -> (k, n)`` when vectorised), or True when ``fun``
        returns the gradient with the value. Without it the evaluator supplies counted
        finite differences.
    vectorized : bool
        Whether ``fun`` (and ``jac``) take a batch.
    name : str, optional
        The problem's name (default: the callable's ``__name__``).
    f_star : float, optional
        The known optimal value: it gives ``Result.success`` a judge.
    x_star : array_like, optional
        A known minimiser.
    lower, upper : array_like, optional
        The bounds as two arrays, instead of ``bounds``.
    """

    def __init__(
        self,
        fun: Callable[..., Any],
        bounds: Any = None,
        *,
        jac: Callable[..., Any] | bool | None = None,
        vectorized: bool = False,
        name: str | None = None,
        f_star: float | None = None,
        x_star: Any = None,
        lower: Any = None,
        upper: Any = None,
    ):
        if not callable(fun):
            raise TypeError(f"fun must be callable, got {type(fun).__name__}")
        if jac is not None and jac is not True and jac is not False and not callable(jac):
            raise TypeError(f"jac must be a callable, True or None, got {jac!r}")
        label: str = name if name else getattr(fun, "__name__", "function")
        if lower is not None or upper is not None:
            lo, up = check_bounds(lower, upper, name=label)
        else:
            lo, up = parse_bounds(bounds, name=label)
        super().__init__(lo, up, name=label, f_star=f_star, x_star=x_star)
        self.fun = fun
        self.jac = jac or None
        self.vectorized = bool(vectorized)

    @property
    def has_gradient(self) -> bool:
        return self.jac is not None

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        if self.jac is True:
            return self._value_and_gradient(X)[0]
        if self.vectorized:
            return self._check_values(self._call(self.fun, X), X)
        out = np.empty(X.shape[0])
        for i, x in enumerate(X):
            out[i] = self._scalar(self._call(self.fun, x), x)
        return out

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        if self.jac is True:
            return self._value_and_gradient(X)[1]
        jac = self._jac()
        if self.vectorized:
            return self._check_grads(self._call(jac, X), X)
        return np.stack([self._check_grads(self._call(jac, x), x[None, :])[0] for x in X])

    def _jac(self) -> Callable[..., Any]:
        """The gradient function (the evaluator asks for gradients only when ``has_gradient``)."""
        if not callable(self.jac):
            raise TypeError(f"{self.name}: no gradient function (jac={self.jac!r})")
        return self.jac

    def _value_and_gradient(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.jac is not True:
            return self._evaluate(X), self._gradient(X)
        if self.vectorized:
            f, g = self._call(self.fun, X)
            return self._check_values(f, X), self._check_grads(g, X)
        fs, gs = np.empty(X.shape[0]), np.empty(X.shape)
        for i, x in enumerate(X):
            f, g = self._call(self.fun, x)
            fs[i] = self._scalar(f, x)
            gs[i] = self._check_grads(g, x[None, :])[0]
        return fs, gs

    # User code runs here; its exceptions are wrapped with the exact point that failed.
    def _call(self, func: Callable[..., Any], x: np.ndarray) -> Any:
        try:
            return func(x.copy())
        except Exception as exc:
            where = (
                f"x = {format_point(x)}"
                if x.ndim == 1
                else f"a batch of {x.shape[0]} points, first {format_point(x[0])}"
            )
            raise ObjectiveError(
                f"{self.name}: user function raised {type(exc).__name__}: {exc} at {where}", x
            ) from exc

    def _scalar(self, value: Any, x: np.ndarray) -> float:
        if value is None:  # np.asarray(None, dtype=float) is NaN: say what really happened
            raise ShapeError(f"{self.name}: fun(x) returned None at x = {format_point(x)} (a missing return?)")
        try:
            return float(np.asarray(value, dtype=float).reshape(()))
        except (TypeError, ValueError) as exc:
            raise ShapeError(
                f"{self.name}: fun(x) must return one number, got {value!r} at x = {format_point(x)}"
                " (pass vectorized=True if it takes a batch)"
            ) from exc

    def _check_values(self, values: Any, X: np.ndarray) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        if v.shape != (X.shape[0],):
            raise ShapeError(f"{self.name}: vectorised fun(X) returned shape {v.shape}, expected ({X.shape[0]},)")
        return v

    def _check_grads(self, grads: Any, X: np.ndarray) -> np.ndarray:
        g = np.asarray(grads, dtype=float)
        if g.size == X.size:
            return g.reshape(X.shape)
        expected = X.shape[1:] if X.shape[0] == 1 else X.shape
        raise ShapeError(f"{self.name}: gradient has shape {g.shape}, expected {expected}")
