"""CMA-ES from pycma (the ``cma`` package, Hansen's reference implementation) as an optframe stage.

``cma`` (one run, no restarts), ``cma:ipop`` (IPOP-CMA-ES: restarts with the population doubled
each time, Auger & Hansen 2005) and ``cma:bipop`` (BIPOP-CMA-ES, Hansen 2009: large-population
restarts interleaved with small-population, small-step ones). All three are the same class
with different defaults, so ``cma(restarts=4, bipop=True)`` and ``cma:bipop(restarts=2)`` work too.

How it runs
    pycma's :class:`cma.CMAEvolutionStrategy` does every generation (sampling, adaptation,
    its own termination tests: ``tolfun``, ``tolx``, stagnation, ...) through ``ask``/``tell``;
    the restart loop is optframe's own, a transcription of the IPOP/BIPOP schedule in pycma's
    ``cma.fmin2`` (same popsize and per-run iteration rules), because ``fmin2`` draws the BIPOP
    regime's random numbers from numpy's global generator and evaluates points one at a time.
    Here each generation is one ``evaluator.batch`` call and every random number comes from the
    run's generator: pycma's ``randn`` option is the run's ``Generator.standard_normal`` and its
    ``seed`` option is ``nan`` ("do not touch numpy's global generator").

Bounds
    pycma runs in the unit cube (``z = (x - lower) / (upper - lower)``) with its own
    ``BoundTransform`` boundary handling, so every point it asks for is inside the box; the
    shared projection (:func:`optframe.bounds.project`) only removes rounding at a bound. The
    initial step ``sigma0`` is therefore a fraction of each variable's range.

Starts
    The first run's mean is the best start point handed over (a previous stage's best, or the
    user's ``x0``), else a uniform draw in the box; every restart starts from a fresh uniform draw.
    The stage hands its best point and its last generation to the next stage (``cma>bfgs``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, start_point
from optframe.bounds import project
from optframe.evaluator import Evaluator
from optframe.extras import require
from optframe.params import Params, param
from optframe.result import Stopping

#: pycma's termination keys -> optframe stop reasons.
_REASONS = {
    "tolfun": "ftol",
    "tolfunhist": "ftol",
    "tolfunrel": "ftol",
    "tolflatfitness": "stalled",
    "tolx": "xtol",
    "tolstagnation": "stalled",
    "tolupsigma": "stalled",
    "noeffectaxis": "stalled",
    "noeffectcoord": "stalled",
    "conditioncov": "stalled",
    "maxiter": "max_iter",
    "tolfacupx": "stalled",
}


@dataclass(frozen=True)
class CMAParams(Params):
    sigma0: float = param(
        0.2, "initial step size sigma_0 as a fraction of each variable's range", low=0, high=1, low_open=True
    )
    popsize: int | None = param(None, "population size lambda of the first run (None: pycma's 4 + 3 ln n)", low=2)
    restarts: int = param(
        0, "restarts with a larger population after the first run (IPOP; BIPOP's small runs come on top)", low=0
    )
    bipop: bool = param(False, "BIPOP: interleave small-population runs with small steps between the large ones")
    incpopsize: float = param(2.0, "population growth factor per large restart", low=1)
    max_iter: int | None = param(None, "generations over all runs (None: only pycma's per-run cap)", low=1)
    tolfun: float = param(1e-11, "pycma's tolfun: end a run when the recent values span less than this", low=0)
    tolx: float = param(1e-11, "pycma's tolx: end a run when steps (in the unit cube) are below this", low=0)


class CMA(Algorithm[CMAParams]):
    """CMA-ES (pycma), with optional IPOP or BIPOP restarts; one batch per generation."""

    role = "global"
    stochastic = True
    requires: ClassVar[tuple[str, ...]] = ("cma",)

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        cma = require("cma", "cma", self.name)
        return _Restarts(cma, self.params, evaluator, rng, stopping.iteration_cap(self.params.max_iter)).run(
            start_point(evaluator, start, rng)
        )


@dataclass(frozen=True)
class IPOPParams(CMAParams):
    restarts: int = param(9, "restarts, each with the population doubled", low=0)


@dataclass(frozen=True)
class BIPOPParams(CMAParams):
    restarts: int = param(9, "large-population restarts (the small-population runs come on top)", low=0)
    bipop: bool = param(True, "BIPOP: interleave small-population runs with small steps between the large ones")


class CMA_IPOP(CMA):
    """IPOP-CMA-ES (pycma): up to 9 restarts, the population doubled at each."""

    params_type = IPOPParams


class CMA_BIPOP(CMA):
    """BIPOP-CMA-ES (pycma's schedule, Hansen 2009): 9 large restarts and the small runs between."""

    params_type = BIPOPParams


class _Restarts:
    """The restart loop: pycma's ``fmin2`` IPOP/BIPOP schedule on the run's evaluator and generator."""

    def __init__(self, cma: Any, p: CMAParams, ev: Evaluator, rng: np.random.Generator, cap: int | None):
        self.cma, self.p, self.ev, self.rng, self.cap = cma, p, ev, rng, cap
        self.width = ev.upper - ev.lower
        self.generations = 0
        self.best_x: np.ndarray | None = None
        self.best_f = np.inf
        self.last: tuple[np.ndarray, np.ndarray] | None = None

    def run(self, x0: np.ndarray) -> Outcome:
        p = self.p
        popsize0, maxiter0 = 0, 0.0  # set by the first run (runs == 0), read only by the later ones
        small_evals, large_evals = 0, 0
        runs, small_runs = 0, 0
        while True:
            sigma_factor, maxiter, popsize, small = 1.0, None, p.popsize, runs == 0
            if runs > 0:
                x0 = self.ev.lower + self.rng.random(self.ev.n) * self.width
                if p.bipop and small_evals < max(1, large_evals):  # fmin2: a small-population run
                    small, small_runs = True, small_runs + 1
                    sigma_factor = 0.01 ** self.rng.uniform()
                    multiplier = p.incpopsize ** (runs - small_runs)
                    popsize = int(popsize0 * multiplier ** (self.rng.uniform() ** 2))
                    maxiter = min(maxiter0, 0.5 * large_evals / popsize)
                else:
                    popsize = int(popsize0 * p.incpopsize ** (runs - small_runs))
                    maxiter = maxiter0
            es = self._strategy(x0, sigma_factor, popsize, maxiter)
            if runs == 0:
                popsize0, maxiter0 = es.popsize, es.opts["maxiter"]
            nfev0 = self.ev.nfev
            capped = self._generations(es)
            if capped:
                return self._outcome("max_iter", "the run's iteration cap was reached")
            if small:
                small_evals += self.ev.nfev - nfev0
            else:
                large_evals += self.ev.nfev - nfev0
            runs += 1
            if runs - small_runs > p.restarts:
                stops = dict(es.stop(check=False))
                reason = next((_REASONS[k] for k in stops if k in _REASONS), "converged")
                return self._outcome(
                    reason,
                    f"pycma ({runs} run{'s' if runs > 1 else ''}) stopped: "
                    + ", ".join(f"{k}={v}" for k, v in stops.items()),
                )

    def _strategy(self, x0: np.ndarray, sigma_factor: float, popsize: int | None, maxiter: float | None) -> Any:
        rng = self.rng
        opts: dict[str, Any] = {
            "bounds": [0.0, 1.0],
            "tolfun": self.p.tolfun,
            "tolx": self.p.tolx,
            "randn": lambda lam, n: rng.standard_normal((int(lam), int(n))),
            "seed": np.nan,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "signals_filename": "",  # no file polled per generation
        }
        if popsize is not None:
            opts["popsize"] = popsize
        if maxiter is not None:
            opts["maxiter"] = max(1, int(maxiter))
        z0 = np.where(self.width > 0, (x0 - self.ev.lower) / np.where(self.width > 0, self.width, 1.0), 0.5)
        return self.cma.CMAEvolutionStrategy(z0, self.p.sigma0 * sigma_factor, opts)

    def _generations(self, es: Any) -> bool:
        """Run ``es`` to its own termination; True when the run's iteration cap ended it."""
        while not es.stop():
            if self.cap is not None and self.generations >= self.cap:
                return True
            Z = np.array(es.ask())
            X = project(self.ev.lower + np.clip(Z, 0.0, 1.0) * self.width, self.ev.lower, self.ev.upper)
            f = self.ev.batch(X)
            self.last = (X, f)
            i = int(np.argmin(f))
            if f[i] < self.best_f:
                self.best_x, self.best_f = X[i].copy(), float(f[i])
            es.tell(list(Z), f.tolist())
            self.generations += 1
            self.ev.iteration()
        return False

    def _outcome(self, reason: str, message: str) -> Outcome:
        if self.last is None or self.best_x is None:
            return Outcome(reason, message)
        X, f = self.last
        return Outcome(reason, message, np.vstack([self.best_x, X]), np.concatenate([[self.best_f], f]))


#: The registered names (entry points ``cma``, ``cma:ipop``, ``cma:bipop``).
__all__ = ["CMA", "CMA_BIPOP", "CMA_IPOP", "BIPOPParams", "CMAParams", "IPOPParams"]
