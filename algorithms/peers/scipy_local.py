"""scipy.optimize.minimize methods as local optimframe stages.

``scipy:lbfgsb``, ``scipy:slsqp``, ``scipy:powell``, ``scipy:nelder_mead`` and
``scipy:trust_constr``. Each refines the best point handed over by the previous stage (or the
given ``x0``; without either, the box centre), so it composes with any global stage:
``em>scipy:lbfgsb``. The problem's bounds are passed to scipy; the gradient-based methods get
the problem's analytic gradient (one fused value-and-gradient call) when it has one. Every
scipy iteration is marked with ``evaluator.iteration()``. scipy's own evaluation caps are
disabled so that the run's budget is the one limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np

from optframe.algorithm import Algorithm, Start, start_point
from optframe.params import Params, param
from optframe.result import Stopping

from ._common import Projected
from .scipy_base import FD_DOC, UNCAPPED, FdChoice, ScipyAlgorithm, message_of


@dataclass(frozen=True)
class LocalParams(Params):
    """Parameters every minimize-based stage has."""

    max_iter: int | None = param(None, "iteration cap (scipy's maxiter; None: scipy's default)", low=1)


@dataclass(frozen=True)
class GradientLocalParams(LocalParams):
    """Parameters of the gradient-based stages."""

    fd: FdChoice = param("scipy", FD_DOC)


LP = TypeVar("LP", bound=LocalParams)


class ScipyLocal(ScipyAlgorithm[LP]):
    """Base of the :func:`scipy.optimize.minimize` stages: subclasses set ``method`` and options."""

    role = "local"
    needs_finite_bounds = False
    method: ClassVar[str] = ""
    uses_gradient: ClassVar[bool] = False

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import minimize

        x0 = start_point(obj.ev, start)
        fun, jac = self.fused(obj, self._fd()) if self.uses_gradient else (obj.fun, None)
        options = self._options(obj, stopping)
        cap = stopping.iteration_cap(self.params.max_iter)
        if cap is not None:
            options["maxiter"] = cap
        return minimize(
            fun,
            x0,
            method=self.method,
            jac=self._jac(jac),
            bounds=self.bounds(obj),
            options=options,
            callback=self.iterate(obj),
        )

    def _fd(self) -> FdChoice:
        """The finite-difference choice of a gradient-based stage (``uses_gradient = True``)."""
        p = self.params
        if not isinstance(p, GradientLocalParams):
            raise TypeError(f"{self.name}: uses_gradient needs GradientLocalParams, got {type(p).__name__}")
        return p.fd

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        return {}

    def _jac(self, jac: Any) -> Any:
        return jac


# --------------------------------------------------------------------------- L-BFGS-B
@dataclass(frozen=True)
class LbfgsbParams(GradientLocalParams):
    maxcor: int = param(10, "stored correction pairs (limited-memory size m)", low=1)
    ftol: float = param(2.220446049250313e-09, "stop when the relative reduction of f is below this", low=0)
    gtol: float = param(1e-5, "stop when the largest projected-gradient component is below this", low=0)
    maxls: int = param(20, "line-search steps per iteration", low=1)


class Lbfgsb(ScipyLocal[LbfgsbParams]):
    """scipy L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995): bounded limited-memory quasi-Newton.

    Stops as ``gtol``, ``ftol``, ``max_iter`` or ``stalled`` (an abnormal line search).
    """

    method = "L-BFGS-B"
    uses_gradient = True

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        p = self.params
        return {
            "maxcor": p.maxcor,
            "ftol": p.ftol,
            "gtol": stopping.gradient_tolerance(p.gtol),
            "maxls": p.maxls,
            "maxfun": UNCAPPED,
        }

    def _reason(self, res: Any) -> str:
        msg = message_of(res).upper()
        if res.status == 0:
            return "gtol" if "GRADIENT" in msg else "ftol"
        if res.status == 1:
            return "max_iter" if "ITERATIONS" in msg else "budget"
        return "stalled"


# --------------------------------------------------------------------------- SLSQP
@dataclass(frozen=True)
class SlsqpParams(GradientLocalParams):
    ftol: float = param(1e-6, "precision goal for f in the stopping test", low=0, low_open=True)


class Slsqp(ScipyLocal[SlsqpParams]):
    """scipy SLSQP (Kraft 1988): sequential least-squares quadratic programming, bounded.

    Stops as ``ftol``, ``max_iter`` or ``stalled`` (any of SLSQP's failure modes).
    """

    method = "SLSQP"
    uses_gradient = True

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        return {"ftol": self.params.ftol}

    def _reason(self, res: Any) -> str:
        return {0: "ftol", 9: "max_iter"}.get(int(res.status), "stalled")


# --------------------------------------------------------------------------- Powell
@dataclass(frozen=True)
class PowellParams(LocalParams):
    xtol: float = param(1e-4, "line-search tolerance on x", low=0, low_open=True)
    ftol: float = param(1e-4, "relative tolerance on f between iterations", low=0, low_open=True)


class Powell(ScipyLocal[PowellParams]):
    """scipy Powell: conjugate-direction search without derivatives, bounded line searches.

    Stops as ``converged`` (its ``xtol``/``ftol`` test), ``max_iter`` or ``stalled``.
    """

    method = "Powell"

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        p = self.params
        # maxiter = scipy's default, so that disabling maxfev does not change it.
        return {"xtol": p.xtol, "ftol": p.ftol, "maxfev": np.inf, "maxiter": 1000 * obj.ev.n}

    def _reason(self, res: Any) -> str:
        return {0: "converged", 1: "budget", 2: "max_iter", 3: "nonfinite"}.get(int(res.status), "stalled")


# --------------------------------------------------------------------------- Nelder-Mead
@dataclass(frozen=True)
class NelderMeadParams(LocalParams):
    xatol: float = param(1e-4, "absolute spread of the simplex in x for convergence", low=0)
    fatol: float = param(1e-4, "absolute spread of the simplex in f for convergence", low=0)
    adaptive: bool = param(False, "dimension-adapted coefficients (Gao & Han 2012)")


class NelderMead(ScipyLocal[NelderMeadParams]):
    """scipy Nelder-Mead simplex (Nelder & Mead 1965), with points kept in the box.

    Stops as ``converged`` (both ``xatol`` and ``fatol`` met) or ``max_iter``.
    """

    method = "Nelder-Mead"

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        p = self.params
        return {"xatol": p.xatol, "fatol": p.fatol, "adaptive": p.adaptive, "maxfev": np.inf, "maxiter": 200 * obj.ev.n}

    def _reason(self, res: Any) -> str:
        return {0: "converged", 1: "budget", 2: "max_iter"}.get(int(res.status), "stalled")


# --------------------------------------------------------------------------- trust-constr
@dataclass(frozen=True)
class TrustConstrParams(GradientLocalParams):
    gtol: float = param(1e-8, "stop when the Lagrangian gradient's norm is below this", low=0)
    xtol: float = param(1e-8, "stop when the trust radius is below this", low=0)
    barrier_tol: float = param(1e-8, "barrier-parameter threshold of the interior-point method", low=0)
    initial_tr_radius: float = param(1.0, "initial trust radius", low=0, low_open=True)


class TrustConstr(ScipyLocal[TrustConstrParams]):
    """scipy trust-constr (Byrd, Hribar & Nocedal 1999): interior point on the box, BFGS Hessian.

    The bounds are not ``keep_feasible`` (scipy's default): with it, trust-constr stops at once
    from a start on the boundary, which previous stages often hand over. An iterate outside the
    box is evaluated at its projection. Stops as ``gtol``, ``xtol`` or ``max_iter``.
    """

    method = "trust-constr"
    uses_gradient = True

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        p = self.params
        return {
            "gtol": stopping.gradient_tolerance(p.gtol),
            "xtol": p.xtol,
            "barrier_tol": p.barrier_tol,
            "initial_tr_radius": p.initial_tr_radius,
        }

    def _jac(self, jac: Any) -> Any:
        return "2-point" if jac is None else jac

    def _reason(self, res: Any) -> str:
        return {0: "max_iter", 1: "gtol", 2: "xtol", 3: "callback"}.get(int(res.status), "stalled")


LOCAL: dict[str, type[Algorithm]] = {
    "lbfgsb": Lbfgsb,
    "slsqp": Slsqp,
    "powell": Powell,
    "nelder_mead": NelderMead,
    "trust_constr": TrustConstr,
}
