"""Helpers shared by the scipy and NLopt wrappers: projected evaluation.

(Start points and the "this run never stops" check are the core's services for every plugin:
:func:`optframe.algorithm.start_point` and :func:`optframe.algorithm.require_stop_rule`.)
"""

from __future__ import annotations

import numpy as np

from optframe.bounds import project
from optframe.evaluator import Evaluator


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

