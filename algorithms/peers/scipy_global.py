"""scipy.optimize's global optimisers as optframe stages.

``scipy:de`` (differential_evolution), ``scipy:dual_annealing``, ``scipy:shgo``,
``scipy:direct`` and ``scipy:basinhopping``. Each runs scipy's own algorithm unchanged, with
scipy's defaults unless a parameter says otherwise, on the evaluator's projected objective (see
:mod:`.scipy_base`). Evaluation caps of scipy's own are disabled so that the run's budget is the
one limit every algorithm shares (DIRECT sizes its work arrays from its cap, so it gets the
remaining budget instead).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from optframe.algorithm import Algorithm, Start, start_point
from optframe.errors import ParameterError
from optframe.params import Params, param
from optframe.result import Stopping

from ._common import Projected
from .scipy_base import FD_DOC, FdChoice, ScipyAlgorithm, message_of

LocalMethod = Literal["L-BFGS-B", "SLSQP", "Powell", "Nelder-Mead"]
_GRADIENT_METHODS = ("L-BFGS-B", "SLSQP")


# --------------------------------------------------------------------------- differential evolution
@dataclass(frozen=True)
class DEParams(Params):
    strategy: Literal[
        "best1bin",
        "best1exp",
        "rand1bin",
        "rand1exp",
        "rand2bin",
        "rand2exp",
        "randtobest1bin",
        "randtobest1exp",
        "currenttobest1bin",
        "currenttobest1exp",
        "best2bin",
        "best2exp",
    ] = param("best1bin", "mutation/crossover strategy")
    max_iter: int | None = param(1000, "generations (scipy's maxiter)", low=1)
    popsize: int = param(15, "population size multiplier: popsize * n members", low=1)
    tol: float = param(0.01, "relative convergence tolerance on the population's values", low=0)
    atol: float = param(0.0, "absolute convergence tolerance", low=0)
    mutation_low: float = param(
        0.5, "differential weight F, dithered in [mutation_low, mutation_high]", low=0, high=2, high_open=True
    )
    mutation_high: float = param(
        1.0, "upper end of the dithering range (equal to mutation_low: no dithering)", low=0, high=2, high_open=True
    )
    recombination: float = param(0.7, "crossover probability CR", low=0, high=1)
    init: Literal["latinhypercube", "sobol", "halton", "random"] = param(
        "latinhypercube", "initial population when the stage starts from nothing"
    )
    polish: bool = param(True, "polish the best member with L-BFGS-B at the end (analytic gradient when there is one)")
    vectorized: bool = param(True, "evaluate each generation as one batch (requires updating='deferred')")
    updating: Literal["immediate", "deferred"] = param("deferred", "when the best member is updated")
    fd: FdChoice = param("scipy", FD_DOC + " (polishing)")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mutation_low > self.mutation_high:
            raise ParameterError(
                f"DEParams: mutation_low = {self.mutation_low!r} > mutation_high = {self.mutation_high!r}"
            )
        if self.vectorized and self.updating == "immediate":
            raise ParameterError(
                "DEParams: vectorized=True evaluates whole generations, so it needs updating='deferred'"
            )


class DifferentialEvolution(ScipyAlgorithm[DEParams]):
    """scipy.optimize.differential_evolution (Storn & Price), one batch per generation.

    Started from a population (a previous stage's), that population, topped up uniformly to
    ``popsize * n`` members, is DE's initial population (its values are evaluated again, as
    scipy does). Hands its final population to the next stage. Stops as ``converged`` (scipy's
    population-spread test) or ``max_iter``.
    """

    role = "global"
    stochastic = True

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import differential_evolution

        p = self.params
        mutation = p.mutation_low if p.mutation_low == p.mutation_high else (p.mutation_low, p.mutation_high)
        init: Any = p.init
        if not start.empty:
            init = start.population(max(5, p.popsize * obj.ev.n), rng, obj.lower, obj.upper)
        return differential_evolution(
            obj.columns if p.vectorized else obj.fun,
            self.bounds(obj),
            strategy=p.strategy,
            maxiter=self.cap(obj, stopping, p.max_iter),
            popsize=p.popsize,
            tol=p.tol,
            atol=p.atol,
            mutation=mutation,
            recombination=p.recombination,
            rng=rng,
            callback=self.iterate(obj),
            polish=self._polisher(obj) if p.polish else False,
            init=init,
            updating=p.updating,
            vectorized=p.vectorized,
        )

    def _polisher(self, obj: Projected) -> Any:
        """scipy's polish (L-BFGS-B in the box), given the analytic gradient when there is one."""
        from scipy.optimize import minimize

        fun, jac = self.fused(obj, self.params.fd)

        def polish(func: Any, x0: np.ndarray, **kwds: Any) -> Any:
            return minimize(fun, x0, method="L-BFGS-B", jac=jac, bounds=kwds["bounds"])

        return polish

    def _reason(self, res: Any) -> str:
        msg = message_of(res)
        if "iterations" in msg:
            return "max_iter"
        return "converged" if "successfully" in msg else "stalled"

    def _population(self, res: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
        return np.array(res.population), np.array(res.population_energies)


# --------------------------------------------------------------------------- dual annealing
@dataclass(frozen=True)
class DualAnnealingParams(Params):
    max_iter: int | None = param(1000, "global search iterations (scipy's maxiter)", low=1)
    initial_temp: float = param(5230.0, "initial temperature", low=0.01, high=5e4)
    restart_temp_ratio: float = param(
        2e-5,
        "re-anneal when the temperature falls to initial_temp * ratio",
        low=0,
        high=1,
        low_open=True,
        high_open=True,
    )
    visit: float = param(2.62, "visiting distribution parameter q_v", low=1, high=3, low_open=True)
    accept: float = param(-5.0, "acceptance distribution parameter q_a", low=-1e4, high=-5)
    no_local_search: bool = param(False, "classic generalised simulated annealing, without local search")
    fd: FdChoice = param("scipy", FD_DOC + " (local searches)")


class DualAnnealing(ScipyAlgorithm[DualAnnealingParams]):
    """scipy.optimize.dual_annealing: generalised simulated annealing with L-BFGS-B local searches.

    Starts from the best start point when there is one. scipy has no per-iteration hook here,
    so the stage marks no iterations (``nit`` stays 0; iteration callbacks are not called).
    Stops as ``max_iter``.
    """

    role = "global"
    stochastic = True

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import dual_annealing

        p, n = self.params, obj.ev.n
        # scipy drops its local-search defaults once minimizer_kwargs is given: restate them.
        local: dict[str, Any] = {
            "method": "L-BFGS-B",
            "bounds": list(zip(obj.lower, obj.upper, strict=True)),
            "options": {"maxiter": min(max(6 * n, 100), 1000)},
        }
        jac = self.separate(obj, p.fd)
        if jac is not None:
            local["jac"] = jac
        return dual_annealing(
            obj.fun,
            self.bounds(obj),
            maxiter=self.cap(obj, stopping, p.max_iter),
            minimizer_kwargs=local,
            initial_temp=p.initial_temp,
            restart_temp_ratio=p.restart_temp_ratio,
            visit=p.visit,
            accept=p.accept,
            maxfun=math.inf,
            rng=rng,
            no_local_search=p.no_local_search,
            x0=start.best(),
        )

    def _reason(self, res: Any) -> str:
        msg = message_of(res)
        if "iteration" in msg:
            return "max_iter"
        return "budget" if "function call" in msg else "stalled"


# --------------------------------------------------------------------------- shgo
@dataclass(frozen=True)
class ShgoParams(Params):
    n: int = param(100, "sampling points per iteration (simplicial: points of the initial complex)", low=1)
    iters: int = param(1, "iterations of the complex construction", low=1)
    sampling_method: Literal["simplicial", "sobol", "halton"] = param("simplicial", "sampling method")
    local: Literal["SLSQP", "L-BFGS-B"] = param("SLSQP", "local minimiser run from the minimiser pool")
    local_ftol: float = param(1e-12, "the local minimiser's ftol (scipy's shgo default)", low=0, low_open=True)
    minimize_every_iter: bool = param(True, "run local searches after every iteration, not only the last")
    fd: FdChoice = param("scipy", FD_DOC + " (local searches)")


class Shgo(ScipyAlgorithm[ShgoParams]):
    """scipy.optimize.shgo: simplicial homology global optimisation (Endres et al. 2018).

    Deterministic (its Sobol and Halton samples are fixed); ignores start points. shgo calls
    its callback only inside the local minimisations, so the marked iterations are the local
    minimiser's (``max_iter`` caps ``iters``, shgo's global iterations). Hands the
    local minima it found (best first) to the next stage. scipy's ``success`` is not used: its
    defaults can report success at a saddle point (six-hump camel); the framework judges.
    Stops as ``max_iter`` after its ``iters`` iterations.
    """

    role = "global"

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import shgo

        p = self.params
        # shgo calls its callback only from the local minimiser: those iterations are the marks.
        local: dict[str, Any] = {"method": p.local, "options": {"ftol": p.local_ftol}, "callback": self.iterate(obj)}
        jac = self.separate(obj, p.fd)
        if jac is not None:
            local["jac"] = jac
        return shgo(
            obj.fun,
            list(zip(obj.lower, obj.upper, strict=True)),
            n=p.n,
            iters=stopping.iteration_cap(p.iters),
            minimizer_kwargs=local,
            sampling_method=p.sampling_method,
            options={"minimize_every_iter": p.minimize_every_iter},
        )

    def _reason(self, res: Any) -> str:
        return "max_iter" if res.get("success", False) else "stalled"

    def _population(self, res: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
        xl = res.get("xl")
        if xl is None or len(xl) == 0:
            return None, None
        return np.atleast_2d(np.array(xl, dtype=float)), np.atleast_1d(np.array(res.funl, dtype=float))


# --------------------------------------------------------------------------- DIRECT
@dataclass(frozen=True)
class DirectParams(Params):
    eps: float = param(1e-4, "minimal improvement a potentially optimal rectangle must promise", low=0)
    max_iter: int = param(1000, "iterations (scipy's maxiter; DIRECT sizes work arrays from it too)", low=1)
    maxfun: int | None = param(
        None,
        "DIRECT's own evaluation cap (it sizes its arrays from it); "
        "None: the run's remaining budget, or 1000 n without a budget",
        low=1,
    )
    locally_biased: bool = param(True, "DIRECT-L (Gablonsky) instead of the original DIRECT")
    vol_tol: float = param(1e-16, "stop when the best rectangle's relative volume is below this", low=0, high=1)
    len_tol: float = param(1e-6, "stop when the best rectangle's relative side measure is below this", low=0, high=1)


class Direct(ScipyAlgorithm[DirectParams]):
    """scipy.optimize.direct: DIviding RECTangles (Jones et al. 1993), DIRECT-L by default.

    Deterministic; ignores start points. Stops as ``budget`` (its evaluation cap), ``max_iter``
    or ``xtol`` (the best rectangle became smaller than ``vol_tol``/``len_tol``).
    """

    role = "global"

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import direct

        p, ev = self.params, obj.ev
        maxfun = p.maxfun or (int(ev.remaining) if math.isfinite(ev.remaining) else 1000 * ev.n)
        return direct(
            obj.fun,
            self.bounds(obj),
            eps=p.eps,
            maxfun=maxfun,
            maxiter=self.cap(obj, stopping, p.max_iter),
            locally_biased=p.locally_biased,
            vol_tol=p.vol_tol,
            len_tol=p.len_tol,
            callback=self.iterate(obj),
        )

    def _reason(self, res: Any) -> str:
        return {1: "budget", 2: "max_iter", 3: "target", 4: "xtol", 5: "xtol"}.get(int(res.status), "stalled")


# --------------------------------------------------------------------------- basin-hopping
@dataclass(frozen=True)
class BasinhoppingParams(Params):
    max_iter: int | None = param(100, "basin-hopping iterations (scipy's niter)", low=1)
    T: float = param(1.0, "temperature of the Metropolis acceptance test", low=0)
    stepsize: float = param(0.5, "initial maximum random displacement per coordinate", low=0, low_open=True)
    interval: int = param(50, "iterations between step-size updates", low=1)
    target_accept_rate: float = param(
        0.5, "acceptance rate the step-size update aims at", low=0, high=1, low_open=True, high_open=True
    )
    stepwise_factor: float = param(0.9, "step-size update factor", low=0, high=1, low_open=True, high_open=True)
    niter_success: int | None = param(None, "stop when the best minimum is unchanged for this many iterations", low=1)
    local: LocalMethod = param("L-BFGS-B", "local minimiser after each jump (bounded)")
    fd: FdChoice = param("scipy", FD_DOC + " (local minimiser)")


class Basinhopping(ScipyAlgorithm[BasinhoppingParams]):
    """scipy.optimize.basinhopping (Wales & Doye 1997) with a bounded local minimiser.

    Starts from the best start point, or a uniform point drawn from the run's generator. Jumps
    may leave the box; the bounded local minimiser starts from the jump projected onto the box.
    Stops as ``max_iter`` or, with ``niter_success``, ``stalled``.
    """

    role = "global"
    stochastic = True
    needs_finite_bounds = False

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import basinhopping

        p = self.params
        x0 = start_point(obj.ev, start, rng)
        if p.local in _GRADIENT_METHODS:
            fun, jac = self.fused(obj, p.fd)
        else:
            fun, jac = obj.fun, None
        local = {"method": p.local, "jac": jac, "bounds": self.bounds(obj)}
        return basinhopping(
            fun,
            x0,
            niter=self.cap(obj, stopping, p.max_iter),
            T=p.T,
            stepsize=p.stepsize,
            minimizer_kwargs=local,
            callback=self.iterate(obj),
            interval=p.interval,
            niter_success=p.niter_success,
            rng=rng,
            target_accept_rate=p.target_accept_rate,
            stepwise_factor=p.stepwise_factor,
        )

    def _reason(self, res: Any) -> str:
        msg = message_of(res)
        if "iterations completed" in msg:
            return "max_iter"
        return "stalled"


GLOBAL: dict[str, type[Algorithm]] = {
    "de": DifferentialEvolution,
    "dual_annealing": DualAnnealing,
    "shgo": Shgo,
    "direct": Direct,
    "basinhopping": Basinhopping,
}
