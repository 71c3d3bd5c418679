"""The evaluator: the one object through which an algorithm sees its problem.

There is one evaluator per run, owned by the core and shared by every stage of a hybrid.
It gives every algorithm the same fair accounting:

* it counts function evaluations (``nfev``) and gradient calls (``njev``) exactly;
* it enforces the evaluation budget exactly: a batch that would cross the budget is cut at the
  budget, those evaluations are recorded, and :class:`~optframe.errors.BudgetExhausted` is
  raised, so no algorithm ever receives a value past the budget;
* it checks that every point lies inside the bounds (an algorithm that leaves the box has a
  bug; bound handling is the algorithm's job, see :func:`optframe.bounds.project`);
* it keeps the best point and a compact trace of ``(nfev, best f)`` at each improvement (its
  base class :class:`~optframe.best_record.BestRecord`);
* it ends the run on a target value or a wall-time limit, checking the clock before each
  evaluation it hands out (see "Time limit" below);
* it latches every stop: once a :class:`~optframe.errors.StopRun` signal (budget, time,
  target, callback, non-finite value) has been raised, every later request raises the same
  signal again and evaluates nothing, so a plugin that swallows the signal (``except
  Exception: pass``) can neither evaluate past it nor hide it: the chain reports the latched
  reason whatever the plugin returns;
* it supplies counted central finite-difference gradients when the problem has none.

Non-finite values (the one documented policy)
    ``+inf`` is an ordinary value: "worse than every finite value" (an infeasible point, as in
    scipy's and nlopt's conventions); it never becomes the best point. NaN and ``-inf`` are not
    values: with ``nonfinite="stop"`` (default) they end the run with
    ``stop_reason="nonfinite"``, the message naming the point and the value, and the best point
    found so far is returned. With ``nonfinite="inf"``, NaN is replaced by ``+inf`` and the run
    goes on (useful for population methods on objectives that fail in corners of the box);
    ``-inf`` still ends the run, since it would become an unbeatable best. A gradient with any
    NaN or infinite component always ends the run: no algorithm can use it.

Time limit
    ``max_time`` is checked before every evaluation handed out. A batch is cut at the limit as
    at the budget: the points evaluated before the clock ran out are recorded, then the run
    ends with ``stop_reason="time"``. A problem that evaluates a batch point by point (a plain
    callable without ``vectorized=True``) is checked before each point, so a run overshoots
    the limit by at most one evaluation; a vectorised problem's batch is one call, checked
    before the call, so the overshoot is at most one batch call.

Exceptions from user code
    are re-raised as :class:`~optframe.errors.ObjectiveError` naming the problem and the point
    (for a batch, the batch's first point unless the problem reports the exact one); an
    exception raised by the callback becomes :class:`~optframe.errors.CallbackError` naming
    the callback and the iteration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .best_record import BestRecord
from .bounds import BoxCheck
from .call_checks import all_finite, objective_error, out_of_bounds_error, single_gradient, single_value
from .errors import (
    BudgetExhausted,
    CallbackError,
    CallbackStop,
    NonFiniteStop,
    ObjectiveError,
    OptframeError,
    ShapeError,
    StopRun,
    TimeLimitReached,
    format_point,
)
from .fdiff import central_difference
from .problem import Problem
from .result import IterationInfo as IterationInfo  # (its old import path, kept)


class Evaluator(BestRecord):
    """Counted, bounded, budgeted access to a problem. See the module docstring for the policy.

    Parameters
    ----------
    problem : Problem
    max_evals : int, optional
        Evaluation budget (function evaluations, finite-difference ones included).
    max_time : float, optional
        Wall-time limit in seconds, checked before each call.
    target : float, optional
        End the run as soon as the best value is ``<= target``.
    nonfinite : {"stop", "inf"}
    callback : callable, optional
        ``callback(IterationInfo)``, called at the end of every iteration; returning True (or
        raising ``StopIteration``) ends the run with ``stop_reason="callback"``.

    Attributes
    ----------
    problem : Problem
        The problem evaluated.
    n : int
        Its dimension.
    lower, upper : ndarray
        Its bounds, ``(n,)`` each (``-inf``/``inf`` where unbounded).
    nfev, njev, nit : int
        Evaluations (finite-difference ones included), gradient evaluations and iterations so
        far; a plugin reads them, never writes them.
    max_evals : float
        The budget (``inf`` without one); :attr:`remaining` is what is left of it.
    max_time : float or None
        The wall-time limit in seconds; :attr:`elapsed` is the time since the evaluator began.
    target : float
        The value that ends the run when reached (``-inf`` without one).
    nonfinite : {"stop", "inf"}
        The non-finite policy (module docstring).
    best_x, best_f : ndarray or None, float
        The best point so far and its value (``None``, ``inf`` before the first evaluation).
    scope_x, scope_f : ndarray or None, float
        The best point since :meth:`begin_scope` (the whole run until a chain starts a scope).
    trace : ndarray
        ``(m, 2)``: ``(nfev, best f)`` at every improvement of the best value; ``trace_length``
        is ``m``.
    stage : str
        The name of the stage now running (set by the chain; shown in error messages).
    """

    def __init__(
        self,
        problem: Problem,
        *,
        max_evals: int | None = None,
        max_time: float | None = None,
        target: float | None = None,
        nonfinite: str = "stop",
        callback: Callable[[IterationInfo], Any] | None = None,
    ):
        if not isinstance(problem, Problem):
            raise TypeError(f"Evaluator needs a Problem, got {type(problem).__name__}")
        if nonfinite not in ("stop", "inf"):
            raise ValueError(f"nonfinite must be 'stop' or 'inf', got {nonfinite!r}")
        if max_evals is not None and (isinstance(max_evals, bool) or not isinstance(max_evals, int) or max_evals < 1):
            raise ValueError(f"max_evals must be a positive integer, got {max_evals!r}")
        if max_time is not None and not 0 < max_time < math.inf:
            raise ValueError(f"max_time must be a positive finite number of seconds, got {max_time!r}")
        self.problem = problem
        self.n = problem.n
        self.lower, self.upper = problem.bounds
        self._box = BoxCheck(self.lower, self.upper)  # the exact, cheap bounds tests
        self.max_evals = max_evals if max_evals is not None else math.inf
        self.max_time = max_time
        self.target = -math.inf if target is None else float(target)
        self.nonfinite = nonfinite
        self.callback = callback
        self.stage = ""
        self.nfev = 0
        self.njev = 0
        self.nit = 0
        self._start_record()  # best point, scope best and trace (optframe.best_record)
        self.start_time = time.perf_counter()
        self._deadline = math.inf if max_time is None else self.start_time + max_time
        self._f = problem._evaluate
        # The latched stop signal (see the module docstring): set by _stop, re-raised by _latched.
        self.stop_signal: StopRun | None = None
        # A batch of a problem that loops over its points is evaluated point by point under a
        # time limit, so the clock is read before each evaluation (FunctionProblem sets it).
        self._timed_rows = max_time is not None and getattr(problem, "vectorized", True) is False
        self._fg = problem._value_and_gradient
        self._g = problem._gradient if problem.has_gradient else None

    # ----------------------------------------------------------------- properties
    @property
    def remaining(self) -> float:
        """Evaluations left in the budget (``inf`` without a budget)."""
        return self.max_evals - self.nfev

    @property
    def elapsed(self) -> float:
        """Seconds since the evaluator was made (the clock ``max_time`` is read on)."""
        return time.perf_counter() - self.start_time

    @property
    def has_gradient(self) -> bool:
        """Whether gradients are analytic (otherwise :meth:`grad` uses counted finite differences)."""
        return self._g is not None

    # ----------------------------------------------------------------- evaluation
    def __call__(self, x: np.ndarray) -> float:
        """``f(x)`` for one point ``(n,)``."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ShapeError(f"{self.problem.name}: point has shape {x.shape}, expected ({self.n},)")
        self._before(1)
        self._check_point(x)
        f = float(self._user(self._f, x[None, :])[0])
        self.nfev += 1
        return self._settle(x, f)

    def batch(self, X: np.ndarray) -> np.ndarray:
        """``f`` for a population ``(k, n)``; returns ``(k,)``."""
        # The hot path of every population method: a few plainly named steps, each as cheap as
        # an exact check allows (the benchmarks in tests/benchmarks/test_evaluator_overhead.py).
        X = self._population(X)
        if self.stop_signal is not None:
            self._latched()
        if X.shape[0] == 0:
            return np.empty(0)
        X, cut = self._admit(X)
        if not self._box.contains(X):  # (NaN is outside)
            self._out_of_bounds(X)
        X, values, late = self._batch_values(X)
        first = self.nfev
        self.nfev = first + X.shape[0]
        values = self._record_batch(X, values, first)
        if late:
            raise self._stop(TimeLimitReached(f"wall-time limit of {self.max_time} s reached"))
        if cut:
            raise self._stop(BudgetExhausted(f"evaluation budget of {self.max_evals} spent"))
        return values

    def _population(self, X: np.ndarray) -> np.ndarray:
        """``X`` as a float ``(k, n)`` array, or a ShapeError."""
        X = np.asarray(X, dtype=float)
        shape = X.shape
        if len(shape) != 2 or shape[1] != self.n:
            raise ShapeError(f"{self.problem.name}: population has shape {shape}, expected (k, {self.n})")
        return X

    def _admit(self, X: np.ndarray) -> tuple[np.ndarray, bool]:
        """The rows of a batch the limits let through: the clock first (none when it has run
        out), then the budget (cut at it); returns them and whether the budget cut the batch.
        """
        if self.max_time is not None and time.perf_counter() > self._deadline:
            raise self._stop(TimeLimitReached(f"wall-time limit of {self.max_time} s reached"))
        allowed = self.max_evals - self.nfev
        if allowed <= 0:
            raise self._stop(BudgetExhausted(f"evaluation budget of {self.max_evals} spent"))
        if X.shape[0] > allowed:
            return X[: int(allowed)], True
        return X, False

    def _batch_values(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """The problem's values of the batch as a float ``(k,)`` array; returns the rows
        evaluated (fewer when a time limit cut a point-by-point batch), their values, and
        whether the limit cut it.
        """
        late = False
        if self._timed_rows and X.shape[0] > 1:
            X, values, late = self._rows_in_time(X)
        else:
            try:
                values = self._f(X)
            except (OptframeError, StopRun):
                raise
            except Exception as exc:
                raise self._objective_error(exc, X) from exc
        if type(values) is not np.ndarray or values.dtype != np.float64:  # (the type test is the cheap one)
            values = np.asarray(values, dtype=float)
        if values.shape != (X.shape[0],):
            raise ShapeError(f"{self.problem.name}: _evaluate returned shape {values.shape}, expected ({X.shape[0]},)")
        return X, values, late

    def _rows_in_time(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """Evaluate a batch point by point while the clock allows (a problem that loops over its
        points anyway loses nothing); returns the evaluated rows, their values, and whether the
        limit cut the batch. The first row always runs: the caller checked the clock before it.
        """
        values = np.empty(X.shape[0])
        for i in range(X.shape[0]):
            if i and time.perf_counter() > self._deadline:
                return X[:i], values[:i], True
            row = X[i : i + 1]
            try:
                values[i] = np.asarray(self._f(row), dtype=float).reshape(-1)[0]
            except (OptframeError, StopRun):
                raise
            except Exception as exc:
                raise self._objective_error(exc, row) from exc
        return X, values, False

    def grad(self, x: np.ndarray) -> np.ndarray:
        """Gradient at one point: analytic when the problem has one, else counted finite differences."""
        x = self._point(x)
        if self._g is None:
            return self._fd_gradient(x)
        self._before(0)
        self._check_point(x)
        g = single_gradient(self._user(self._g, x[None, :]), self.n)
        self.njev += 1
        self._check_gradient(x, g)
        return g

    def value_and_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """``(f(x), grad f(x))``: one evaluation and one gradient call, computed together when the
        problem shares the work (e.g. forward kinematics).
        """
        x = self._point(x)
        if self._g is None:
            f = self(x)
            return f, self._fd_gradient(x)
        self._before(1)
        self._check_point(x)
        f, g = self._user(self._fg, x[None, :])
        f, g = single_value(f), single_gradient(g, self.n)
        self.nfev += 1
        self.njev += 1
        f = self._settle(x, f)
        self._check_gradient(x, g)
        return f, g

    def residuals(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residuals ``r (m,)`` and their Jacobian ``J (m, n)`` at one point, for least-squares
        stages: counted as one evaluation and one gradient call. The best-point record uses
        the problem's own value ``f(x)``, so it agrees with every other stage of a chain.
        """
        x = self._point(x)
        if not self.problem.has_residuals:
            raise TypeError(f"{self.problem.name} has no residuals; a least-squares stage cannot run on it")
        self._before(1)
        self._check_point(x)
        X = x[None, :]
        r = np.asarray(self._user(self.problem._residuals, X), dtype=float)[0]
        J = np.asarray(self._user(self.problem._residual_jacobian, X), dtype=float)[0]
        f = float(self._user(self._f, X)[0])
        if J.shape != (r.size, self.n):
            raise ShapeError(
                f"{self.problem.name}: residual Jacobian has shape {J.shape}, expected ({r.size}, {self.n})"
            )
        self.nfev += 1
        self.njev += 1
        self._settle(x, f)
        if not (all_finite(r) and all_finite(J)):
            message = f"{self.problem.name}: residuals or their Jacobian are not finite at x = {format_point(x)}"
            raise self._stop(NonFiniteStop(message, x.copy(), r))
        return r, J

    def iteration(self, x: np.ndarray | None = None, fun: float | None = None) -> None:
        """Mark the end of one iteration of the running algorithm (drives ``nit`` and the callback)."""
        if self.stop_signal is not None:
            self._latched()
        self.nit += 1
        if self.callback is None:
            return
        info = IterationInfo(
            self.nit,
            self.nfev,
            self.njev,
            self.best_x if x is None else x,
            self.best_f if fun is None else fun,
            self.stage,
        )
        try:
            stop = self.callback(info)
        except StopIteration:
            stop = True
        except (OptframeError, StopRun):
            raise
        except Exception as exc:
            name = getattr(self.callback, "__qualname__", None) or type(self.callback).__name__
            raise CallbackError(
                f"{self.problem.name}: callback {name} raised {type(exc).__name__}: {exc} "
                f"at iteration {self.nit} (nfev = {self.nfev}"
                + (f", stage {self.stage!r}" if self.stage else "")
                + "); optframe calls callback(info) with an optframe.IterationInfo (info.x, "
                "info.fun, info.nit, info.nfev), not scipy's xk"
            ) from exc
        if stop:
            raise self._stop(CallbackStop("callback asked to stop"))

    # ----------------------------------------------------------------- internals
    def _point(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ShapeError(f"{self.problem.name}: point has shape {x.shape}, expected ({self.n},)")
        return x

    def _before(self, cost: int) -> None:
        if self.stop_signal is not None:
            self._latched()
        if self.nfev + cost > self.max_evals:
            raise self._stop(BudgetExhausted(f"evaluation budget of {self.max_evals} spent"))
        if self.max_time is not None and time.perf_counter() > self._deadline:
            raise self._stop(TimeLimitReached(f"wall-time limit of {self.max_time} s reached"))

    def _stop(self, signal: StopRun) -> StopRun:
        """Latch ``signal`` (the first one wins) and return it to be raised."""
        if self.stop_signal is None:
            self.stop_signal = signal
        return signal

    def lift_cap(self, max_evals: float) -> None:
        """Restore the run's budget ``max_evals`` after a stage's own cap (``budget=``, a restart's
        share). A budget stop latched at the cap is released when the run's budget is not spent,
        so the next stage may evaluate; any other latched signal stays.
        """
        self.max_evals = max_evals
        if isinstance(self.stop_signal, BudgetExhausted) and self.nfev < max_evals:
            self.stop_signal = None

    def _latched(self) -> None:
        """The run has ended: raise the latched signal again (a plugin swallowed it)."""
        signal = self.stop_signal
        assert signal is not None
        raise signal.with_traceback(None)

    def _check_point(self, x: np.ndarray) -> None:
        if not self._box.contains_point(x):
            self._out_of_bounds(x[None, :])

    def bounds_for(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The bounds as read-only ``(k, n)`` arrays ``(lower, upper)``, for elementwise work on
        a population of ``k`` points (cached for the last few ``k``: on small arrays numpy's
        broadcasting of an ``(n,)`` operand costs more than the arithmetic itself).
        """
        return self._box.shaped(k)

    def _out_of_bounds(self, X: np.ndarray) -> None:
        raise out_of_bounds_error(self.problem.name, self.stage, X, self.lower, self.upper)

    def _objective_error(self, exc: Exception, X: np.ndarray) -> ObjectiveError:
        return objective_error(self.problem.name, exc, X)

    def _user(self, func: Callable[..., Any], X: np.ndarray) -> Any:
        try:
            return func(X)
        except (OptframeError, StopRun):
            raise
        except Exception as exc:
            raise self._objective_error(exc, X) from exc

    def _check_gradient(self, x: np.ndarray, g: np.ndarray) -> None:
        if not all_finite(g):
            raise self._stop(
                NonFiniteStop(
                    f"{self.problem.name}: gradient is not finite ({format_point(g)}) at x = {format_point(x)}",
                    x.copy(),
                    g,
                )
            )

    def _fd_gradient(self, x: np.ndarray) -> np.ndarray:
        """Central differences inside the bounds (:mod:`optframe.fdiff`): 2n counted evaluations
        (fewer at a bound), plus one gradient call in ``njev``.
        """
        g = central_difference(self.batch, x, self.lower, self.upper)
        self.njev += 1
        self._check_gradient(x, g)
        return g
