"""Step rules of the quasi-Newton loop: the paper's fixed step (MDFP Step 9) and a strong-Wolfe
line search. A rule returns the accepted :class:`Step` or a :class:`StepFailure` saying why
it found none (a value, as scipy's line search reports ``alpha=None``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from optframe.bounds import project
from optframe.evaluator import Evaluator


class Step(NamedTuple):
    """The point a step rule accepted: ``x_new``, ``f(x_new)``, ``grad f(x_new)`` and ``p = x_new - x``."""

    x: np.ndarray
    f: float
    g: np.ndarray
    p: np.ndarray


@dataclass(frozen=True)
class StepFailure:
    """A step rule found no acceptable point; ``reason`` says why (it goes into the message)."""

    reason: str


@dataclass(frozen=True)
class FixedStep:
    """MDFP Step 9: ``x_{k+1} = x_k + lambda d_k`` with one fixed ``lambda`` (no line search).

    ``project=True`` projects ``x_{k+1}`` onto the box; with ``project=False`` (the faithful
    reproduction, where the paper has no bounds) a step that leaves the box ends the run,
    because the evaluator never evaluates outside it. A projected step that does not move
    (the direction points out of the box at a bound) ends the run as stalled.
    """

    lam: float
    project: bool = True

    def __call__(
        self, ev: Evaluator, x: np.ndarray, f: float, g: np.ndarray, d: np.ndarray, free: np.ndarray | None
    ) -> Step | StepFailure:
        y = x + self.lam * d
        if self.project:
            np.maximum(y, ev.lower, out=y)  # project() in place
            np.minimum(y, ev.upper, out=y)
        elif not (np.all(y >= ev.lower) and np.all(y <= ev.upper)):
            return StepFailure("the step leaves the box (projection is off: faithful mode)")
        p = y - x
        if not np.count_nonzero(p):
            return StepFailure("the projected step is zero (the direction points out of the box at a bound)")
        fy, gy = ev.value_and_grad(y)
        return Step(y, fy, gy, p)


@dataclass(frozen=True)
class WolfeLineSearch:
    """Strong-Wolfe line search on the feasible segment of ``x + a d`` (Nocedal & Wright, Algs. 3.5-3.6).

    Accepts ``a`` with ``f(x + a d) <= f + c1 a g^T d`` (sufficient decrease) and
    ``|g(x + a d)^T d| <= c2 |g^T d|`` (curvature). The first trial is ``a = 1`` (the
    quasi-Newton step), cut to ``a_max``, the largest step that stays in the box; the bracket
    grows by doubling up to ``a_max`` and is zoomed by safeguarded cubic interpolation. At
    ``a_max`` sufficient decrease alone is accepted (a bound stops the step). Each trial costs
    one evaluation and one gradient call. If no trial decreases ``f`` the search fails.
    """

    c1: float = 1e-4
    c2: float = 0.9
    max_trials: int = 20

    def __call__(
        self, ev: Evaluator, x: np.ndarray, f: float, g: np.ndarray, d: np.ndarray, free: np.ndarray | None
    ) -> Step | StepFailure:
        slope0 = float(g @ d)
        if not slope0 < 0.0:
            return StepFailure("the search direction is not a descent direction")
        a_max = max_feasible_step(x, d, ev.lower, ev.upper)
        if not a_max > 0.0:
            return StepFailure("no feasible step along the search direction")
        search = _Search(ev, x, f, d, slope0, self.c1, self.c2, self.max_trials)
        return search.run(min(1.0, a_max), a_max)


class _Search:
    """State of one line search: the trials evaluated and the best acceptable one."""

    def __init__(
        self,
        ev: Evaluator,
        x: np.ndarray,
        f0: float,
        d: np.ndarray,
        slope0: float,
        c1: float,
        c2: float,
        max_trials: int,
    ):
        self.ev, self.x, self.f0, self.d, self.slope0 = ev, x, f0, d, slope0
        self.c1, self.c2, self.left = c1, c2, max_trials
        self.best: Step | None = None  # the lowest trial with sufficient decrease

    def phi(self, a: float) -> tuple[float, float, Step]:
        """``f(x + a d)`` and its slope ``g^T d`` (the point is projected to remove rounding)."""
        y = project(self.x + a * self.d, self.ev.lower, self.ev.upper)
        fy, gy = self.ev.value_and_grad(y)
        self.left -= 1
        trial = Step(y, fy, gy, y - self.x)
        if self.armijo(a, fy) and (self.best is None or fy < self.best.f):
            self.best = trial
        return fy, float(gy @ self.d), trial

    def armijo(self, a: float, fa: float) -> bool:
        return fa <= self.f0 + self.c1 * a * self.slope0 and fa < self.f0

    def curvature(self, slope: float) -> bool:
        return abs(slope) <= -self.c2 * self.slope0

    def fallback(self) -> Step | StepFailure:
        if self.best is not None:
            return self.best
        return StepFailure("the line search found no decrease")

    def run(self, a: float, a_max: float) -> Step | StepFailure:
        a_prev, f_prev, s_prev = 0.0, self.f0, self.slope0
        first = True
        while self.left > 0:
            fa, sa, trial = self.phi(a)
            if not self.armijo(a, fa) or (not first and fa >= f_prev):
                return self.zoom(a_prev, f_prev, s_prev, a, fa, sa)
            if self.curvature(sa):
                return trial
            if sa >= 0.0:
                return self.zoom(a, fa, sa, a_prev, f_prev, s_prev)
            if a >= a_max:
                return trial  # a bound ends the step: sufficient decrease is all we can ask
            a_prev, f_prev, s_prev, first = a, fa, sa, False
            a = min(2.0 * a, a_max)
        return self.fallback()

    def zoom(self, a_lo: float, f_lo: float, s_lo: float, a_hi: float, f_hi: float, s_hi: float) -> Step | StepFailure:
        while self.left > 0:
            width = abs(a_hi - a_lo)
            if width <= 1e-14 * max(1.0, abs(a_lo)):
                break
            a = _cubic_minimiser(a_lo, f_lo, s_lo, a_hi, f_hi, s_hi)
            inner = (min(a_lo, a_hi) + 0.1 * width, max(a_lo, a_hi) - 0.1 * width)
            if a is None or not inner[0] <= a <= inner[1]:
                a = 0.5 * (a_lo + a_hi)  # safeguard: bisect when interpolation is unreliable
            fa, sa, trial = self.phi(a)
            if not self.armijo(a, fa) or fa >= f_lo:
                a_hi, f_hi, s_hi = a, fa, sa
                continue
            if self.curvature(sa):
                return trial
            if sa * (a_hi - a_lo) >= 0.0:
                a_hi, f_hi, s_hi = a_lo, f_lo, s_lo
            a_lo, f_lo, s_lo = a, fa, sa
        return self.fallback()


def _cubic_minimiser(a: float, fa: float, sa: float, b: float, fb: float, sb: float) -> float | None:
    """Minimiser of the cubic matching values and slopes at ``a`` and ``b`` (N&W Eq. 3.59)."""
    d1 = sa + sb - 3.0 * (fa - fb) / (a - b)
    disc = d1 * d1 - sa * sb
    if not disc >= 0.0 or not math.isfinite(disc):
        return None
    d2 = math.copysign(math.sqrt(disc), b - a)
    denom = sb - sa + 2.0 * d2
    if denom == 0.0:
        return None
    t = b - (b - a) * (sb + d2 - d1) / denom
    return t if math.isfinite(t) else None


def max_feasible_step(x: np.ndarray, d: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The largest ``a >= 0`` with ``lower <= x + a d <= upper`` (``inf`` if unbounded)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(d > 0.0, (upper - x) / d, np.where(d < 0.0, (lower - x) / d, np.inf))
    return float(np.min(room)) if room.size else math.inf
