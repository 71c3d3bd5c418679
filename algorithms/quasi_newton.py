"""The one quasi-Newton loop shared by MDFP, DFP and BFGS.

A quasi-Newton method keeps an approximation ``H`` of the inverse Hessian, steps along
``d = -H g`` and corrects ``H`` from the step ``p = x_{k+1} - x_k`` and the gradient change
``q = g_{k+1} - g_k``. The three registered methods differ only in two strategies:

* the **inverse-Hessian update**, an :class:`~.hessian_updates.InverseHessianUpdate` object
  (in the spirit of scipy's ``HessianUpdateStrategy``): ``DFP_UPDATE`` (Yin, Wang & Wei 2011,
  Eq. 13 and Step 13 of MDFP) or ``BFGS_UPDATE`` (module :mod:`.hessian_updates`);
* the **step rule**: ``FixedStep`` (the paper's fixed step ``lambda``, MDFP Step 9) or
  ``WolfeLineSearch`` (a strong-Wolfe line search, the standard DFP and BFGS), module
  :mod:`.step_rules`.

Bounds are handled by projection (:func:`optframe.bounds.project`, the shared policy). The
fixed step projects the trial point onto the box; the line search keeps to the feasible
segment of ``x + a d`` and, with the active-set option, fixes the variables that sit at a
bound with the gradient pointing out of the box, so the step is a descent step of the free
variables.

A step rule returns the accepted :class:`Step` or a :class:`StepFailure` saying why it found
none (a value, as scipy's line search reports ``alpha=None``), never a bare string.

Every function value and gradient goes through the evaluator (``value_and_grad``: one
evaluation and one gradient call per trial point), so counts, budget and best point are exact.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import ClassVar, TypeVar

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, require_stop_rule, start_point
from optframe.call_checks import all_finite
from optframe.errors import ParameterError
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping

from .hessian_updates import (
    BFGS_UPDATE,
    DFP_UPDATE,
    UPDATES,
    BFGSUpdate,
    DFPUpdate,
    InverseHessianUpdate,
    bfgs_from,
    bfgs_update,
    dfp_from,
    dfp_update,
)
from .step_rules import FixedStep, Step, StepFailure, WolfeLineSearch, max_feasible_step

# The update rules and step rules live in their own modules; they are re-exported here.
__all__ = [
    "BFGS_UPDATE",
    "DFP_UPDATE",
    "UPDATES",
    "BFGSUpdate",
    "DFPUpdate",
    "FixedStep",
    "InverseHessianUpdate",
    "LineSearchMethod",
    "LineSearchParams",
    "QuasiNewton",
    "Step",
    "StepFailure",
    "WolfeLineSearch",
    "bfgs_from",
    "bfgs_update",
    "dfp_from",
    "dfp_update",
    "max_feasible_step",
    "start_point",
]


# --------------------------------------------------------------------- the loop
def free_variables(x: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Variables not held at a bound: at a lower bound with ``g > 0`` or at an upper bound with
    ``g < 0`` the gradient points out of the box, and such a variable stays fixed this step.
    """
    return ~(((x <= lower) & (g > 0.0)) | ((x >= upper) & (g < 0.0)))


@dataclass(frozen=True)
class QuasiNewton:
    """Configuration of the shared loop.

    Parameters
    ----------
    update : InverseHessianUpdate or {"dfp", "bfgs"}
        Inverse-Hessian update, :data:`DFP_UPDATE` (Eq. 13) or :data:`BFGS_UPDATE` (or its name).
    step : FixedStep or WolfeLineSearch
        The step rule.
    gtol : float
        ``epsilon``: stop when the gradient norm is below it (MDFP Steps 7-8, 15).
    cap : int or None
        Iteration cap (``None``: none; then the budget or the time limit must end the run).
    curvature : bool
        Skip the update when ``p^T q <= 0`` (the curvature condition, Eq. 14) or
        ``q^T H q <= 0``; without it such an update is applied as written. In both modes a
        non-finite search direction (from a non-finite ``H``) ends the run as ``"nonfinite"``.
    active_set : bool
        Fix the variables held at a bound (:func:`free_variables`), search the free ones with
        the free block of ``H`` and measure convergence by the free part of the gradient
        (the projected gradient). Off: the plain ``||g||`` of the paper.
    scale_h0 : bool
        Before the first update, scale ``H = I`` by ``p^T q / q^T q`` (Nocedal & Wright Eq. 6.20).
    restart : bool
        When the step rule fails with ``H != I``, reset ``H = I`` and try once more.
    """

    update: InverseHessianUpdate
    step: FixedStep | WolfeLineSearch
    gtol: float
    cap: int | None
    curvature: bool = True
    active_set: bool = False
    scale_h0: bool = False
    restart: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.update, str):  # the shorthand: an update by its name
            if self.update not in UPDATES:
                raise ParameterError(f"unknown inverse-Hessian update {self.update!r}; valid: {', '.join(UPDATES)}")
            object.__setattr__(self, "update", UPDATES[self.update])

    def run(self, ev: Evaluator, x0: np.ndarray) -> Outcome:
        """Minimise from ``x0`` (inside the box); returns why the loop ended (``k`` steps in the message)."""
        lower, upper = ev.lower, ev.upper
        x = np.array(x0, dtype=float)
        f, g = ev.value_and_grad(x)  # Step 4 (with f, so the best point is tracked)
        n = x.size
        H = np.eye(n)  # Step 2
        identity, skipped, k = True, 0, 0
        while True:
            free = free_variables(x, g, lower, upper) if self.active_set else None
            gnorm = math.sqrt(float(np.dot(g, g))) if free is None else float(np.linalg.norm(g[free]))
            if gnorm < self.gtol:  # Steps 7-8 and 15
                return Outcome("gtol", f"||g|| = {gnorm:.3g} < {self.gtol:g} after {k} steps{_skips(skipped)}")
            if self.cap is not None and k >= self.cap:
                return Outcome("max_iter", f"{k} steps, ||g|| = {gnorm:.3g}{_skips(skipped)}")
            d = -np.dot(H, g) if free is None else feasible_direction(H, g, x, lower, upper, free)  # Steps 6, 14
            if not all_finite(d):
                return Outcome(
                    "nonfinite",
                    f"the search direction is not finite after {k} steps "
                    "(H overflowed, or Step 13 divided by p^T q = 0)",
                )
            trial = self.step(ev, x, f, g, d, free)  # Step 9 (and 10)
            if isinstance(trial, StepFailure):
                if self.restart and not identity:
                    H, identity = np.eye(n), True
                    continue
                return Outcome("stalled", f"{trial.reason} after {k} steps, ||g|| = {gnorm:.3g}")
            y, fy, gy, p = trial  # p: Step 12
            q = gy - g  # Step 11
            if free is not None:
                q = np.where(free, q, 0.0)  # curvature information of the free variables only
            H, used = self._updated(H, p, q, identity)  # Step 13
            identity = identity and not used
            skipped += not used
            x, f, g = y, fy, gy
            k += 1  # Step 16
            ev.iteration()

    def _updated(self, H: np.ndarray, p: np.ndarray, q: np.ndarray, identity: bool) -> tuple[np.ndarray, bool]:
        """``H_{k+1}`` and whether the update was applied (the safeguards may skip it)."""
        # (np.dot: the same products as @, at a lower per-call cost on small arrays)
        update = self.update.apply
        pq = np.dot(p, q)
        if self.curvature:
            if not pq > 0.0:  # Eq. 14 fails: the update would lose positive definiteness
                return H, False
            H0 = H * (pq / np.dot(q, q)) if self.scale_h0 and identity else H
            Hq = np.dot(H0, q)
            qHq = np.dot(q, Hq)
            if not qHq > 0.0:  # only rounding can cause this with H positive definite
                return H, False
            # (a non-finite H, which only overflow could give, makes d non-finite: the run then ends)
            return update(H0, p, Hq, pq, qHq), True
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.scale_h0 and identity:
                H = H * (pq / (q @ q))
            Hq = H @ q
            return update(H, p, Hq, pq, q @ Hq), True


def direction(H: np.ndarray, g: np.ndarray, free: np.ndarray | None) -> np.ndarray:
    """``d = -H g`` (Steps 6 and 14, Eq. 15); with an active set, ``d_F = -H_FF g_F`` and ``d_A = 0``."""
    if free is None or free.all():
        steepest: np.ndarray = -(H @ g)
        return steepest
    d = np.zeros_like(g)
    d[free] = -(H[np.ix_(free, free)] @ g[free])
    return d


def feasible_direction(
    H: np.ndarray, g: np.ndarray, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, free: np.ndarray
) -> np.ndarray:
    """:func:`direction` on the free variables, also fixing any free variable at a bound that
    ``d`` would push out of the box (so the feasible step is positive). ``-H_FF g_F`` stays a
    descent direction for every free set because a principal block of a positive definite
    ``H`` is positive definite.
    """
    free = free.copy()
    while True:
        d = direction(H, g, free)
        blocked = free & (((x <= lower) & (d < 0.0)) | ((x >= upper) & (d > 0.0)))
        if not blocked.any():
            return d
        free &= ~blocked


def _skips(skipped: int) -> str:
    return f" ({skipped} updates skipped by the curvature safeguard)" if skipped else ""


def require_cap(name: str, cap: int | None, ev: Evaluator) -> None:
    """Deprecated: use :func:`optframe.algorithm.require_stop_rule` ``(evaluator, name, cap)``."""
    warnings.warn(
        "quasi_newton.require_cap is deprecated: use optframe.algorithm.require_stop_rule",
        DeprecationWarning,
        stacklevel=2,
    )
    require_stop_rule(ev, name, cap)


# --------------------------------------------------------------------- DFP and BFGS
@dataclass(frozen=True)
class LineSearchParams(Params):
    """Parameters of the standard quasi-Newton methods (DFP, BFGS) with a Wolfe line search."""

    gtol: float = param(1e-6, "epsilon: stop when the projected gradient norm is below it", low=0, low_open=True)
    max_iter: int | None = param(1000, "iteration cap; None: none (then a budget or time limit is needed)", low=1)
    c1: float = param(
        1e-4, "c1: sufficient-decrease constant of the Wolfe conditions", low=0, high=1, low_open=True, high_open=True
    )
    c2: float = param(
        0.9,
        "c2: curvature constant of the strong Wolfe conditions (c1 < c2 < 1)",
        low=0,
        high=1,
        low_open=True,
        high_open=True,
    )
    max_ls: int = param(20, "trial points per line search (each costs one f and one gradient)", low=1)
    scale_h0: bool = param(True, "scale H = I by p^T q / q^T q before the first update (N&W Eq. 6.20)")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.c1 < self.c2:
            raise ParameterError(f"{type(self).__qualname__}: need c1 < c2, got c1 = {self.c1!r}, c2 = {self.c2!r}")


def run_line_search_method(
    name: str,
    update: InverseHessianUpdate,
    params: LineSearchParams,
    evaluator: Evaluator,
    start: Start,
    stopping: Stopping,
) -> Outcome:
    """DFP or BFGS: the shared loop with a Wolfe line search, the active set, the curvature
    safeguard and a restart from ``H = I`` when a line search fails.

    Bounds: variables held at a bound (the gradient pointing out of the box) are fixed for the
    step, the free ones move along ``-H_FF g_F`` and the line search stays on the feasible
    segment; convergence is ``||g_F|| < gtol`` (the projected gradient). A failed line search
    restarts from ``H = I`` once; a second failure ends the run as ``"stalled"``.
    ``H = I`` is scaled by ``p^T q / q^T q`` before the first update (``scale_h0``).

    No start point: the box centre; a population: its best point. Each line-search trial
    costs one evaluation and one gradient call.

    Parameters
    ----------
    gtol : float
        ``epsilon`` for the projected gradient norm.
    max_iter : int or None
        Iteration cap.
    c1, c2 : float
        Wolfe constants (``0 < c1 < c2 < 1``).
    max_ls : int
        Trials per line search.
    scale_h0 : bool
        Initial scaling of ``H``.
    """
    cap = stopping.iteration_cap(params.max_iter)
    require_stop_rule(evaluator, name, cap)
    loop = QuasiNewton(
        update=update,
        step=WolfeLineSearch(params.c1, params.c2, params.max_ls),
        gtol=stopping.gradient_tolerance(params.gtol),
        cap=cap,
        curvature=True,
        active_set=True,
        scale_h0=params.scale_h0,
        restart=True,
    )
    return loop.run(evaluator, start_point(evaluator, start))


LP = TypeVar("LP", bound=LineSearchParams)


class LineSearchMethod(Algorithm[LP]):
    """The standard quasi-Newton method with a Wolfe line search in a box; a subclass (DFP,
    BFGS) sets ``name``, its parameters class and ``update``, its :class:`InverseHessianUpdate`.
    """

    update: ClassVar[InverseHessianUpdate]
    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        return run_line_search_method(self.name, self.update, self.params, evaluator, start, stopping)
