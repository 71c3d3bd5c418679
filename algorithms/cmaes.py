"""optframe's own covariance matrix adaptation evolution strategy (CMA-ES).

A transcription of Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772 (2016),
equation numbers below are that text's. Written because pycma's per-generation bookkeeping
(``ask``/``tell``) costs more per evaluation than a cheap objective (the overhead target of
issue 12). A generation is one draw of ``z ~ N(0, I)`` from the run's generator, four compiled
kernels on pre-allocated arrays (:mod:`optframe.algorithms._cmaes_kernels`: sampling and
repair, ranking, the updates, the eigendecomposition and the coordinate tests; about 30 us at
n = 10 where numpy calls cost about 100 us) and one ``evaluator.batch`` call.

The strategy (``(mu/mu_w, lambda)``-CMA-ES; by default with positive recombination weights
only, ``active=True`` adds the tutorial's negative weights for the worst steps)
    * sampling (Eqs. 38-40): ``y_k = B D z_k``, ``x_k = m + sigma y_k``, ``z_k ~ N(0, I)``;
    * weights (Eq. 49, the positive half): ``w_i ~ ln((lambda + 1) / 2) - ln i``, ``i <= mu``,
      summing to 1, ``mu = floor(lambda / 2)``, ``mu_eff = 1 / sum w_i^2``;
    * the mean (Eq. 41, ``c_m = 1``): ``m <- m + sigma sum w_i y_{i:lambda}``;
    * path-length control (Eqs. 43-44) with ``c_sigma`` and ``d_sigma`` of Eq. 55;
    * the rank-one and rank-mu covariance update (Eqs. 45, 47) with ``c_c`` (Eq. 56),
      ``c_1`` (Eq. 57), ``c_mu`` (Eq. 58), ``alpha_cov = 2``, and the stall of ``p_c`` by
      ``h_sigma`` (the tutorial's Table 1 footnote and its ``delta(h_sigma)`` correction);
    * ``active=True``: the lambda - mu worst steps enter the rank-mu term with the negative
      weights of Eqs. 50-53, each scaled by ``n / ||C^{-1/2} y_i||^2`` (Eq. 46), and Eq. 47's
      factor uses the sum of all weights. Off by default: measured (10-D, ``cmaes`` vs
      ``cmaes(active=True)``) it saves about 25 % of the evaluations on ellipsoids and
      Rosenbrock, but IPOP on rotated Rastrigin solved 6/8 seeds with it against 7/8 without;
    * the eigendecomposition ``C = B D^2 B^T`` lazily, every
      ``max(1, floor(1 / (10 n (c_1 + c_mu))))`` generations (the tutorial's section B.2,
      "Strategy internal numerical effort"), so ``B``, ``D`` and ``C^{-1/2}`` lag ``C`` by a few
      generations in between, as the tutorial allows.

Working space and bounds
    The strategy runs in the unit cube of the box, ``z = (x - lower) / (upper - lower)``, so
    ``sigma0`` is a fraction of each variable's range. A sample outside the cube is *repaired*
    by projection onto it and ranked by ``f(projection) + alpha ||z - projection||^2`` (the
    tutorial's appendix on boundaries: "repair, and penalise the distance"); the update uses the
    unrepaired sample, so the distribution is not distorted and the penalty pulls it back.
    ``alpha`` is the generation's spread of ``f`` divided by ``sigma^2`` (a point one step outside
    ranks like the generation's worst), so the rule is invariant to scaling ``f`` and needs no
    tuning; ties (a flat ``f``) are broken by the distance. Every point handed to the evaluator
    is the projection, so the box is never left and no evaluation is spent on resampling.
    (Mirroring was the alternative; it feeds the update samples that are not ``N(m, sigma^2 C)``.)

Termination (the tutorial's section B.3 and pycma's defaults), each mapped to an optframe reason
    ``tolfun`` (the best values of the last ``10 + ceil(30 n / lambda)`` generations and the
    current generation's values span less than ``tolfun``) -> ``ftol``; ``tolx`` (``sigma`` times
    every ``sqrt(C_ii)`` and every ``|p_c,i|`` below ``tolx``) -> ``xtol``; stagnation (the median
    of the recent best and median values no better than ``120 + 30 n / lambda`` generations
    before), condition number of ``C`` above ``1e14``, no effect of a principal axis or of a
    coordinate on the mean, ``sigma`` blown up (``sigma / sigma0 > 1e20 sqrt(max eig C)``), a flat
    fitness for 10 generations -> ``stalled``; ``max_iter`` -> ``max_iter``.

Starts and hand-over
    The initial mean is the best start point handed over (a previous stage's best or ``x0``),
    else a uniform draw in the box from the run's generator (so ``cmaes*(grow=2)``, IPOP,
    restarts from fresh points). The stage hands its best point and its last generation to the
    next stage (``cmaes>bfgs``). Every random number comes from the run's generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import median

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, start_point
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping

from . import _cmaes_kernels as kernels

#: The termination rules -> optframe stop reasons (as the pycma stage maps pycma's keys).
_REASONS = {
    "tolfun": "ftol",
    "tolx": "xtol",
    "tolstagnation": "stalled",
    "conditioncov": "stalled",
    "noeffectaxis": "stalled",
    "noeffectcoord": "stalled",
    "tolupsigma": "stalled",
    "tolflatfitness": "stalled",
    "maxiter": "max_iter",
}
#: Condition number of C above which the run ends (the tutorial's B.3, pycma's ``conditioncov``).
MAX_CONDITION = 1e14
#: ``sigma / sigma0`` above this times ``sqrt(max eig C)``: sigma blew up (pycma's ``tolupsigma``).
TOL_UP_SIGMA = 1e20
#: Consecutive generations of equal values after which the run ends (flat fitness).
FLAT_GENERATIONS = 10


@dataclass(frozen=True)
class CMAESParams(Params):
    sigma0: float = param(
        0.2, "initial step size sigma_0 as a fraction of each variable's range", low=0, high=1, low_open=True
    )
    popsize: int | None = param(None, "population size lambda (None: 4 + floor(3 ln n), the tutorial's default)", low=2)
    max_iter: int | None = param(None, "generation cap (None: only the stage's own termination rules)", low=1)
    tolfun: float = param(
        1e-11, "end when the recent best values and the generation's values span less than this", low=0
    )
    active: bool = param(
        False,
        "active CMA: negative recombination weights for the worst steps in the "
        "covariance update (the tutorial's Eqs. 46, 53)",
    )
    tolx: float = param(
        1e-11, "end when sigma times every sqrt(C_ii) and |p_c,i| (in the unit cube) is below this", low=0
    )


class CMAES(Algorithm[CMAESParams]):
    """CMA-ES after Hansen's tutorial (2016), with compiled bookkeeping; one batch per generation.

    No restarts of its own: write ``cmaes*(grow=2)`` for IPOP-CMA-ES (the population doubles at
    every restart, see :mod:`optframe.restart`). See the module docstring for the update
    equations, the bound rule and the termination rules.
    """

    role = "global"
    stochastic = True
    population_param = "popsize"

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        cap = stopping.iteration_cap(self.params.max_iter)
        x0 = start_point(evaluator, start, rng)
        return _Strategy(self.params, evaluator, rng, x0).run(cap)


class _Strategy:
    """One CMA-ES run: the state (Table 1's constants, m, sigma, C, p_sigma, p_c) and its loop."""

    def __init__(self, p: CMAESParams, ev: Evaluator, rng: np.random.Generator, x0: np.ndarray):
        self.p, self.ev, self.rng = p, ev, rng
        n = self.n = ev.n
        self.lower = ev.lower.astype(float)
        self.width = ev.upper - ev.lower
        safe = np.where(self.width > 0, self.width, 1.0)
        self.mean = np.where(self.width > 0, (x0 - self.lower) / safe, 0.5)
        self.sigma = self.sigma0 = float(p.sigma0)
        lam = self.lam = p.popsize if p.popsize is not None else 4 + int(math.floor(3 * math.log(n)))
        mu = self.mu = lam // 2
        w = math.log((lam + 1) / 2) - np.log(np.arange(1, mu + 1))  # Eq. 49, positive part
        self.w = w / w.sum()
        mueff = self.mueff = 1.0 / float(self.w @ self.w)
        self.cs = (mueff + 2) / (n + mueff + 5)  # Eq. 55
        self.ds = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (n + 1)) - 1) + self.cs  # Eq. 55
        self.cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)  # Eq. 56
        self.c1 = 2 / ((n + 1.3) ** 2 + mueff)  # Eq. 57, alpha_cov = 2
        self.cmu = min(1 - self.c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff))  # Eq. 58
        self.chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))  # E||N(0, I)||, below Eq. 44
        self.ps_factor = math.sqrt(self.cs * (2 - self.cs) * mueff)  # Eq. 43
        self.pc_factor = math.sqrt(self.cc * (2 - self.cc) * mueff)  # Eq. 45
        self.eigen_every = max(1, int(1 / (10 * n * (self.c1 + self.cmu))))  # section B.2
        self.ps = np.zeros(n)
        self.pc = np.zeros(n)
        self.C = np.eye(n)
        self.BD = np.eye(n)  # B diag(D): y = BD z (Eq. 39)
        self.invsqrtC = np.eye(n)  # C^{-1/2} = B D^{-1} B^T (Eq. 43)
        self.dmax, self.condition = 1.0, 1.0
        self.upper = ev.upper.astype(float)
        self.Y = np.empty((lam, n))
        self.d2 = np.empty(lam)
        self.hsig_limit = (1.4 + 2 / (n + 1)) * self.chi_n  # h_sigma's threshold (Table 1's footnote)
        # the weights of Eq. 47's k ranked steps (mu, or all lambda when active) and of p_c
        k = lam if p.active else mu
        self.mw = np.empty(k + 1)  # their weights c_mu w_i (w°_i for the negative ones, Eq. 46) and c_1
        self.mw[:mu] = self.cmu * self.w
        self.mw[k] = self.c1
        self.w_neg = self._negative_weights() if p.active else np.empty(0)
        self.w_sum = 1.0 + float(self.w_neg.sum())  # sum of all w_j in Eq. 47's first factor
        self.generation = 0
        self.eigen_at = 0
        self.best_x: np.ndarray | None = None
        self.best_f = math.inf
        self.last: tuple[np.ndarray, np.ndarray] | None = None
        self.best_hist: list[float] = []
        self.median_hist: list[float] = []
        self.flat = 0

    # ----------------------------------------------------------------- the loop
    def run(self, cap: int | None) -> Outcome:
        while True:
            if cap is not None and self.generation >= cap:
                return self._outcome("maxiter", f"{self.generation} generations")
            f, order = self._generation()
            self._update(order)
            self.generation += 1
            self.ev.iteration()
            stop = self._termination(f, order)
            if stop:
                return self._outcome(
                    stop,
                    f"{stop} after {self.generation} generations of {self.lam} "
                    f"(sigma = {self.sigma:.3g}, best f = {self.best_f:.6g})",
                )

    def _generation(self) -> tuple[np.ndarray, np.ndarray]:
        """Sample (Eqs. 38-40), repair onto the cube, evaluate, rank with the distance penalty."""
        X = np.empty((self.lam, self.n))  # a fresh array: the last generation is handed over
        repaired = kernels.sample(
            self.rng.standard_normal((self.lam, self.n)),
            self.BD,
            self.sigma,
            self.mean,
            self.width,
            self.lower,
            self.upper,
            self.Y,
            X,
            self.d2,
        )
        f = self.ev.batch(X)
        self.last = (X, f)
        i = int(f.argmin())
        if f[i] < self.best_f:
            self.best_x, self.best_f = X[i].copy(), float(f[i])
        return f, kernels.rank(f, self.d2, self.sigma, repaired)

    def _negative_weights(self) -> np.ndarray:
        """Active CMA's weights of the lambda - mu worst steps (Eq. 53)."""
        lam, mu, n, c1, cmu = self.lam, self.mu, self.n, self.c1, self.cmu
        w = math.log((lam + 1) / 2) - np.log(np.arange(mu + 1, lam + 1))  # Eq. 49, i > mu (w'_i <= 0)
        if not (w < 0).any():
            return np.zeros(lam - mu)
        mueff_neg = float(w.sum()) ** 2 / float(w @ w)  # Eq. 51
        alpha = min(
            1 + c1 / cmu,  # alpha_mu^-, Eq. 50
            1 + 2 * mueff_neg / (self.mueff + 2),  # alpha_mueff^-, Eq. 51
            (1 - c1 - cmu) / (n * cmu),
        )  # alpha_posdef^-, Eq. 52
        return alpha * w / float(np.abs(w).sum())  # Eq. 53, the negative case

    def _update(self, order: np.ndarray) -> None:
        """Mean, step size and covariance from the ranked steps (Eqs. 41-47)."""
        cs, cc = self.cs, self.cc
        hsig_norm = math.sqrt(1 - (1 - cs) ** (2 * (self.generation + 1)))
        norm_ps, hsig = kernels.update_mean_and_paths(
            self.Y,
            order,
            self.w,
            self.mean,
            self.ps,
            self.pc,
            self.invsqrtC,
            self.sigma,
            cs,
            self.ps_factor,
            cc,
            self.pc_factor,
            hsig_norm,
            self.hsig_limit,
        )
        self.sigma *= math.exp(cs / self.ds * (norm_ps / self.chi_n - 1))  # Eq. 44
        delta = 0.0 if hsig else cc * (2 - cc)  # delta(h_sigma), the footnote of Eq. 47
        decay = 1 + self.c1 * delta - self.c1 - self.cmu * self.w_sum  # Eq. 47 (sum w = 1 without active weights)
        kernels.update_covariance(
            self.C, self.Y, order, self.mw, self.pc, self.invsqrtC, decay, self.cmu * self.n, self.w_neg
        )
        if self.generation - self.eigen_at >= self.eigen_every:
            self.eigen_at = self.generation
            self.dmax, self.condition = kernels.decompose(self.C, self.BD, self.invsqrtC)

    # ----------------------------------------------------------------- termination
    def _termination(self, f: np.ndarray, order: np.ndarray) -> str | None:
        """The first termination rule that holds (the tutorial's B.3), or None."""
        n, lam, gen = self.n, self.lam, self.generation
        best, worst = float(f[order[0]]), float(f[order[-1]])
        self.best_hist.append(best)
        self.median_hist.append(float(f[order[lam // 2]]))
        if best == float(f[order[min(lam - 1, int(math.ceil(0.1 + lam / 4)))]]):  # flat fitness
            self.flat += 1
            self.sigma *= math.exp(0.2 + self.cs / self.ds)  # the tutorial's escape from a plateau
            if self.flat >= FLAT_GENERATIONS:
                return "tolflatfitness"
        else:
            self.flat = 0
        recent = 10 + int(math.ceil(30 * n / lam))
        if gen >= recent:
            hist = self.best_hist[-recent:]
            if max(max(hist), worst) - min(min(hist), best) < self.p.tolfun:
                return "tolfun"
        tolx, no_effect = kernels.coordinate_tests(
            self.mean, self.sigma, self.C, self.pc, self.BD, gen % n, self.p.tolx
        )
        if tolx:
            return "tolx"
        window = 120 + int(math.ceil(30 * n / lam))
        if gen > window:
            best_h, median_h = self.best_hist, self.median_hist
            if median(best_h[-20:]) >= median(best_h[-window : -window + 20]) and median(median_h[-20:]) >= median(
                median_h[-window : -window + 20]
            ):
                return "tolstagnation"
            del best_h[:-window], median_h[:-window]
        if self.condition > MAX_CONDITION:
            return "conditioncov"
        if no_effect:
            return "noeffectaxis" if no_effect == 1 else "noeffectcoord"
        if self.sigma / self.sigma0 > TOL_UP_SIGMA * self.dmax:
            return "tolupsigma"
        return None

    def _outcome(self, key: str, message: str) -> Outcome:
        reason = _REASONS[key]
        if self.last is None or self.best_x is None:
            return Outcome(reason, message)
        X, f = self.last
        return Outcome(reason, message, np.vstack([self.best_x, X]), np.concatenate([[self.best_f], f]))


__all__ = ["CMAES", "CMAESParams"]
