"""Helpers shared by the scipy and NLopt wrappers: projected evaluation.

(Start points and the "this run never stops" check are the core's services for every plugin:
:func:`optframe.algorithm.start_point` and :func:`optframe.algorithm.require_stop_rule`.)
"""

from __future__ import annotations

import warnings

import numpy as np

from optframe.algorithm import Start, require_stop_rule
from optframe.algorithm import start_point as _start_point
from optframe.bounds import project
from optframe.evaluator import Evaluator

__all__ = ["Projected", "require_stop_rule", "start_point"]


def start_point(start: Start, ev: Evaluator, who: str, rng: np.random.Generator | None = None) -> np.ndarray:
    """Deprecated: use :func:`optframe.algorithm.start_point` ``(evaluator, start, rng)``."""
    warnings.warn(
        "peers._common.start_point is deprecated: use optframe.algorithm.start_point(evaluator, start, rng)",
        DeprecationWarning,
        stacklevel=2,
    )
    return _start_point(ev, start, rng)


class Projected:
    """The objective as the peers call it: points projected onto the box, then evaluated.

    Projection (the one shared bound policy) only moves points a peer placed outside the box
    (Nelder-Mead and Powell steps, basin-hopping jumps, rounding at a bound); points inside are
    evaluated as given. All calls are counted by the evaluator.
    """

    def __init__(self, ev: Evaluator):
        self.ev = ev
        self.lower, self.upper = ev.lower, ev.upper

    def point(self, x: np.ndarray) -> np.ndarray:
        return project(np.asarray(x, dtype=float).reshape(self.ev.n), self.lower, self.upper)

    def fun(self, x: np.ndarray) -> float:
        return self.ev(self.point(x))

    def grad(self, x: np.ndarray) -> np.ndarray:
        return self.ev.grad(self.point(x))

    def fun_and_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        return self.ev.value_and_grad(self.point(x))

    def columns(self, X: np.ndarray) -> np.ndarray:
        """Values of the points in the columns of ``X`` ``(n, S)`` (scipy's vectorised layout)."""
        return self.ev.batch(project(np.asarray(X, dtype=float).T, self.lower, self.upper))
