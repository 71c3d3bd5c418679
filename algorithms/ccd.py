"""CCD: cyclic coordinate descent (for IK: Wang & Chen 1991's per-joint closed form)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from optframe.algorithm import Algorithm, Outcome, Start, start_point
from optframe.bounds import project
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping

#: Name of the optional problem hook: ``problem.ccd_update(x, i) -> new value of x[i]``.
HOOK = "ccd_update"


@dataclass(frozen=True)
class CCDParams(Params):
    max_iter: int | None = param(100, "sweeps over all coordinates (iteration cap); None: none", low=1)
    ftol: float = param(1e-12, "stop when a sweep lowers f by <= ftol * max(1, |f|)", low=0)
    xatol: float = param(1e-9, "absolute tolerance of each 1-D bounded minimisation", low=0, low_open=True)
    maxfun: int = param(100, "evaluations per 1-D minimisation", low=1)
    radius: float = param(
        1.0, "half-width (times max(1, |x_i|)) of the 1-D search along an unbounded variable", low=0, low_open=True
    )
    use_hook: bool = param(True, "use the problem's closed-form ccd_update(x, i) when it offers one")


class CCD(Algorithm[CCDParams]):
    """Cyclic coordinate descent: one bounded 1-D minimisation per coordinate, in turn.

    A sweep visits ``i = 1, ..., n``; for each it minimises ``t -> f(x_1, ..., t, ..., x_n)``
    over ``[l_i, u_i]`` with a bounded Brent search (``scipy.optimize.minimize_scalar``,
    ``method="bounded"``), every evaluation going through the evaluator, and keeps the new
    value only if it lowers ``f``. Along a variable with an infinite bound the search interval
    is ``x_i +- radius * max(1, |x_i|)``, cut to the bounds.

    Problem hook (Wang & Chen 1991): when the problem has a method ``ccd_update(x, i)``
    returning the best value of coordinate ``i`` with the others fixed (for inverse
    kinematics, the closed-form rotation of one joint), it replaces the 1-D search; the value
    is projected onto ``[l_i, u_i]``, evaluated once (counted) and kept only if it lowers
    ``f``. The hook's own work is the problem's and is not counted as an evaluation.

    Stopping: ``max_iter`` sweeps, or a sweep that lowers ``f`` by at most
    ``ftol * max(1, |f|)`` (reason ``"ftol"``). No start point: the box centre; a population:
    its best point.

    Parameters
    ----------
    max_iter : int or None
        Number of sweeps.
    ftol : float
        Relative decrease per sweep below which the run ends.
    xatol : float
        Tolerance in ``x_i`` of the 1-D minimisation.
    maxfun : int
        Evaluations per 1-D minimisation.
    radius : float
        Relative half-width of the search along an unbounded variable.
    use_hook : bool
        Use ``problem.ccd_update`` when available.
    """

    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        p = self.params
        cap = stopping.iteration_cap(p.max_iter)
        hook = getattr(evaluator.problem, HOOK, None) if p.use_hook else None
        x = start_point(evaluator, start)
        f = evaluator(x)
        sweep = 0
        while cap is None or sweep < cap:
            f_before = f
            for i in range(evaluator.n):
                x, f = self._coordinate(evaluator, x, f, i, hook)
            sweep += 1
            evaluator.iteration()
            if not f_before - f > p.ftol * max(1.0, abs(f)):
                return Outcome("ftol", f"sweep {sweep} lowered f by {f_before - f:.3g}")
        return Outcome("max_iter", f"{sweep} sweeps")

    def _coordinate(
        self, ev: Evaluator, x: np.ndarray, f: float, i: int, hook: Callable[[np.ndarray, int], float] | None
    ) -> tuple[np.ndarray, float]:
        """One coordinate step: the hook's closed form or a bounded 1-D search; kept if better."""
        lo, hi = self._interval(ev, x, i)
        if hi <= lo:
            return x, f  # a fixed variable
        y = x.copy()
        if hook is not None:
            y[i] = float(np.clip(hook(x.copy(), i), ev.lower[i], ev.upper[i]))
            if y[i] == x[i]:
                return x, f
            fy = ev(y)
        else:

            def along(t: float) -> float:
                y[i] = min(max(t, lo), hi)  # Brent stays inside; this only removes rounding
                return ev(y)

            res = minimize_scalar(
                along,
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": self.params.xatol, "maxiter": self.params.maxfun},
            )
            y[i] = min(max(float(res.x), lo), hi)
            fy = float(res.fun)
        return (y, fy) if fy < f else (x, f)

    def _interval(self, ev: Evaluator, x: np.ndarray, i: int) -> tuple[float, float]:
        lo, hi = float(ev.lower[i]), float(ev.upper[i])
        if math.isfinite(lo) and math.isfinite(hi):
            return lo, hi
        half = self.params.radius * max(1.0, abs(float(x[i])))
        centre = project(np.array([x[i]]), np.array([lo]), np.array([hi]))[0]
        return max(lo, centre - half), min(hi, centre + half)
