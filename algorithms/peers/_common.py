"""Helpers shared by the scipy and NLopt wrappers: start points and projected evaluation."""

from __future__ import annotations

import numpy as np

from optframe.algorithm import Start
from optframe.bounds import project, require_finite
from optframe.errors import ParameterError
from optframe.evaluator import Evaluator


def start_point(start: Start, ev: Evaluator, who: str, rng: np.random.Generator | None = None) -> np.ndarray:
    """The best start point; without one, a uniform draw from ``rng`` or (``rng=None``) the box centre.

    Deterministic local peers start at the centre so that a run does not depend on the seed;
    stochastic peers draw their start from the run's generator.
    """
    x0 = start.best()
    if x0 is not None:
        return x0
    require_finite(ev.lower, ev.upper, f"{who} (started without a start point)")
    if rng is None:
        return 0.5 * (ev.lower + ev.upper)
    return ev.lower + rng.random(ev.n) * (ev.upper - ev.lower)


def require_stop_rule(ev: Evaluator, who: str, own_cap: float | None = None) -> None:
    """Refuse a run that nothing would end (no budget, no time limit, no cap of the peer's own)."""
    if own_cap is None and np.isinf(ev.remaining) and ev.max_time is None:
        raise ParameterError(f"{who} never stops by itself: give max_evals, max_time or the peer's own cap")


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

