"""Levenberg-Marquardt: the standard local refiner for least-squares problems (e.g. IK)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, start_point
from optframe.bounds import project
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping


@dataclass(frozen=True)
class LMParams(Params):
    max_iter: int | None = param(200, "iterations (accepted or rejected steps); None: until another rule stops", low=1)
    mu0: float = param(
        1e-3, "initial damping, relative to the largest diagonal entry of the model Hessian", low=0, low_open=True
    )
    up: float = param(4.0, "damping factor after a rejected step", low=1, low_open=True)
    down: float = param(0.25, "damping factor after an accepted step", low=0, high=1, low_open=True, high_open=True)
    gtol: float = param(1e-12, "stop when the projected ||grad f||_inf <= gtol (grad f = 2 J^T r)", low=0)
    xtol: float = param(1e-15, "stop when an accepted step is <= xtol * (xtol + ||x||)", low=0)
    ftol: float = param(0.0, "stop when f = sum(r^2) <= ftol (0: off)", low=0)
    mu_max: float = param(1e16, "damping beyond which the run stalls (no descent step exists)", low=0, low_open=True)


class LevenbergMarquardt(Algorithm[LMParams]):
    """Levenberg-Marquardt on the problem's residuals, with bounds by projection.

    Each iteration solves ``(J^T J + mu I) dx = -J^T r`` (Levenberg 1944; Marquardt 1963) for
    the free variables (a variable at a bound whose descent direction points out of the box is
    held for that step: a projected Newton step, as in Bertsekas 1982), projects ``x + dx``
    onto the box (:func:`optframe.bounds.project`, the shared policy), and
    keeps the trial if it lowers ``||r||^2``; the damping ``mu`` shrinks by ``down`` after an
    accepted step and grows by ``up`` after a rejected one. Variables the problem marks
    periodic (an attribute ``periodic``, a boolean mask; IK with released limits marks its
    revolute joints on ``[-pi, pi]``) are wrapped into their bounds instead of clipped, so a
    joint can turn past +-pi.

    Residuals and their Jacobian come from ``evaluator.residuals(x)`` (one counted evaluation
    and one counted gradient call per trial point), and the step uses the Gauss-Newton model
    ``2 J^T J`` of the Hessian of ``f = r.r``. A problem without residuals gets Levenberg's
    damped Newton step on a BFGS model of the Hessian built from ``evaluator.value_and_grad``
    (analytic or counted finite-difference gradients), so ``lm`` runs on any problem.

    Stopping: the projected gradient ``||grad f||_inf`` over the free variables ``<= gtol``
    ("gtol"), ``sum(r^2) <= ftol`` ("converged"), an accepted step below ``xtol`` ("xtol"),
    damping beyond ``mu_max`` ("stalled"), or ``max_iter`` iterations. A least-squares
    stationary point of an unreachable IK target stops with "gtol" too; whether it is a
    solution is the problem's judge's call.

    Parameters
    ----------
    max_iter : int or None
    mu0 : float
        Initial damping, times the largest diagonal entry of the model Hessian (Madsen, Nielsen
        and Tingleff 2004).
    up, down : float
        Damping update factors.
    gtol, xtol, ftol : float
        Stopping tolerances.
    mu_max : float
        Damping at which the run stalls.
    """

    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        p = self.params
        cap = stopping.iteration_cap(p.max_iter)
        gtol = stopping.gradient_tolerance(p.gtol)
        periodic = self._periodic(evaluator)
        model = _Residuals(evaluator) if evaluator.problem.has_residuals else _QuasiNewton(evaluator)
        x = start_point(evaluator, start)
        f, G, H0 = model.at(x)
        H = np.eye(x.size) if H0 is None else H0  # (both models give one at the start)
        mu = p.mu0 * max(float(np.max(np.diag(H))), 1e-300)
        it = 0
        while cap is None or it < cap:
            free = self._free(evaluator, x, G, periodic)
            pg = float(np.max(np.abs(G[free]), initial=0.0))
            if pg <= gtol:
                return Outcome("gtol", f"projected ||grad f||_inf = {pg:.3g}")
            if p.ftol > 0 and f <= p.ftol:  # ftol = 0 is off (f may be negative on non-least-squares problems)
                return Outcome("converged", f"f = {f:.3g}")
            y = self._trial(evaluator, x, H, G, mu, periodic, free)
            it += 1
            if y is None or not (y - x).any():
                mu *= p.up  # the damped step vanished (rounding) or went nowhere after projection
            else:
                fy, Gy, Hy = model.at(y)
                if fy < f:
                    step = float(np.linalg.norm(y - x))
                    H = model.updated(H, y - x, Gy - G, Hy)
                    x, f, G = y, fy, Gy
                    mu *= p.down
                    if step <= p.xtol * (p.xtol + float(np.linalg.norm(x))):
                        evaluator.iteration()
                        return Outcome("xtol", f"step {step:.3g}")
                else:
                    mu *= p.up
            evaluator.iteration()
            if mu > p.mu_max:
                return Outcome("stalled", f"damping reached {mu:.3g} without a descent step")
        return Outcome("max_iter", f"{it} iterations")

    @staticmethod
    def _periodic(ev: Evaluator) -> np.ndarray | None:
        mask = getattr(ev.problem, "periodic", None)
        if mask is None:
            return None
        mask = np.asarray(mask, dtype=bool)
        mask = mask & np.isfinite(ev.lower) & np.isfinite(ev.upper)
        return mask if mask.any() else None

    @staticmethod
    def _free(ev: Evaluator, x: np.ndarray, g: np.ndarray, periodic: np.ndarray | None) -> np.ndarray:
        """Variables not held at a bound: at a bound with the descent direction -g pointing out
        of the box a variable is fixed for this step (so the projected step stays a descent
        step of the others, instead of stalling against the bound).
        """
        held = ((x <= ev.lower) & (g > 0)) | ((x >= ev.upper) & (g < 0))
        if periodic is not None:
            held &= ~periodic
        return ~held

    @staticmethod
    def _trial(
        ev: Evaluator,
        x: np.ndarray,
        H: np.ndarray,
        G: np.ndarray,
        mu: float,
        periodic: np.ndarray | None,
        free: np.ndarray,
    ) -> np.ndarray | None:
        Hf = H[np.ix_(free, free)]
        Hf[np.diag_indices_from(Hf)] += mu
        try:
            step = np.linalg.solve(Hf, -G[free])
        except np.linalg.LinAlgError:
            return None
        y = x.copy()
        y[free] += step
        if periodic is not None:
            lo, span = ev.lower[periodic], ev.upper[periodic] - ev.lower[periodic]
            y[periodic] = lo + np.mod(y[periodic] - lo, span)
        return project(y, ev.lower, ev.upper)


class _Residuals:
    """The least-squares model: ``f = r.r``, ``grad f = 2 J^T r``, Hessian ``~ 2 J^T J``."""

    def __init__(self, ev: Evaluator):
        self.ev = ev

    def at(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        r, J = self.ev.residuals(x)
        return float(r @ r), 2.0 * (J.T @ r), 2.0 * (J.T @ J)

    @staticmethod
    def updated(H: np.ndarray, s: np.ndarray, y: np.ndarray, H_new: np.ndarray | None) -> np.ndarray:
        return H if H_new is None else H_new


class _QuasiNewton:
    """Fallback without residuals: f and its gradient from the evaluator, the Hessian by BFGS
    updates (Levenberg's damped Newton step with a quasi-Newton model).
    """

    def __init__(self, ev: Evaluator):
        self.ev = ev
        self.first = True

    def at(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray | None]:
        f, g = self.ev.value_and_grad(x)
        return f, g, (np.eye(x.size) if self.first else None)

    def updated(self, H: np.ndarray, s: np.ndarray, y: np.ndarray, _: object) -> np.ndarray:
        sy = float(s @ y)
        if sy <= 1e-12 * float(np.linalg.norm(s) * np.linalg.norm(y)):
            return H  # no curvature information along s: keep the model
        if self.first:  # scale the initial identity to the observed curvature (Nocedal & Wright 6.20)
            H = np.eye(s.size) * (float(y @ y) / sy)
            self.first = False
        Hs = H @ s
        updated: np.ndarray = H - np.outer(Hs, Hs) / float(s @ Hs) + np.outer(y, y) / sy
        return updated
