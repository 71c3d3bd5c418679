"""Electromagnetism-like mechanism (EM) of Birbil & Fang (2003), as Yin, Wang & Wei (2011), Sec. 2, state it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping
from optframe.sizing import DEFAULT_SHARE, iterations, population

from . import _em_kernels
from ._em_kernels import charges, total_force

__all__ = ["EM", "EMParams", "best_first", "charges", "initial_population", "iterate", "local_search", "total_force"]

#: Birbil & Fang's rule of thumb quoted in the paper's Sec. 2.5: 25 iterations per dimension.
ITERATIONS_PER_DIMENSION = 25


@dataclass(frozen=True)
class EMParams(Params):
    m: int | Literal["auto"] = param(
        10,
        "m: population size (number of sample points, Sec. 2.1; the paper uses 10); 'auto': "
        "max(10, 4 + floor(3 ln n)) (optframe.sizing)",
        low=2,
    )
    max_iter: int | None | Literal["auto"] = param(
        30,
        "iterations (the paper: 30, or 100 for Trid(6) and Michalewicz(5)); None: 25 n (Sec. 2.5); "
        "'auto': 25 n capped at `share` of the budget left (optframe.sizing)",
        low=1,
    )
    share: float = param(
        DEFAULT_SHARE, "the share of the budget left that max_iter='auto' may spend", low=0, high=1, low_open=True
    )
    target: float | None = param(
        None, "stage target: end EM (only EM, not the run) once the best f <= target (the IK protocol: 0.1)"
    )
    local_search: Literal["off", "best", "all"] = param(
        "off", "Birbil & Fang's local search: off (the paper's runs), on the best point, or on all points"
    )
    delta: float = param(
        1e-3, "delta: local-search step length as a fraction of max_k (u_k - l_k)", low=0, low_open=True
    )
    lsiter: int = param(10, "LSITER: trial points per coordinate in the local search", low=1)


class EM(Algorithm[EMParams]):
    """Electromagnetism-like mechanism (Birbil & Fang 2003; Yin, Wang & Wei 2011, Eqs. 5-8).

    A population of ``m`` points is attracted towards better points and repelled by worse ones.
    Each iteration is: local search (optional), charges and total forces, movement.

    * **Initialisation** (Eq. 5): ``theta_k^i = l_k + rand * (u_k - l_k)``. Start points, when
      given, come first (best first, at most ``m``) and the rest is sampled uniformly; known
      start values are not evaluated again.
    * **Local search** (Birbil & Fang's ``Local(LSITER, delta)``, off by default as in the paper's
      runs): for each selected point and each coordinate ``k`` a direction sign is drawn once
      (``lambda_1 > 0.5``: up), then up to ``LSITER`` trials ``y_k = x_k +- lambda_2 * Length``
      with ``lambda_2 ~ U(0, 1)`` and ``Length = delta * max_k (u_k - l_k)``; the first trial
      that improves ``f`` replaces the point and ends that coordinate's trials. Deliberate
      differences from Birbil & Fang's printed pseudo-code: the trial counter restarts for
      every coordinate (the printed one is set once, so only the first coordinate would ever
      be searched) and counts ``LSITER`` trials (the printed one starts at 1: ``LSITER - 1``),
      and a trial is projected onto the box (the printed one may leave it). The selected
      points are searched side by side, one batch of evaluations per trial.
    * **Charges** (Eq. 6): ``q^i = exp(-n (f_i - f_best) / sum_k (f_k - f_best))`` with ``n``
      the dimension; all charges are 1 when every value equals the best, and a point with the
      value ``+inf`` (the evaluator's "worse than everything", also NaN under
      ``nonfinite="inf"``) gets charge 0.
    * **Total force** (Eq. 7): ``F^i = sum_{j != i} s_ij (theta^j - theta^i) q^i q^j /
      ||theta^j - theta^i||^2`` with ``s_ij = +1`` (attraction) if ``f_j < f_i`` and ``-1``
      (repulsion) otherwise. Coincident points exert no force on each other.
    * **Movement** (Eq. 8): every point but the best moves to ``theta^i + lambda F^i/||F^i||
      R_NG`` with one ``lambda ~ U(0, 1)`` per point, where ``R_NG`` is the room left towards
      the upper bound (``u_k - theta_k``) where the force component is positive and towards
      the lower bound (``theta_k - l_k``) otherwise, so every point stays feasible (the result
      is projected onto the box only to remove rounding). The best point does not move, and a
      point with zero total force stays where it is (neither is evaluated again).

    Eqs. 6-8 run as one compiled kernel (:mod:`optframe.algorithms._em_kernels`); the random
    numbers are drawn here, from the run's generator, and the moved points are evaluated here,
    as one batch through the evaluator.

    Stopping: ``max_iter`` iterations (``None``: ``25 n``), the stage ``target`` (which ends
    only this stage, so a following local stage still runs; ``Stopping.target`` ends the whole
    run), or the run's budget and time limit. The final population and its values are handed
    to the next stage (``Outcome.population``, ``population_f``), best point first: the
    population is kept in that order (row 0 is ``theta^best``) so that the moved points are
    the contiguous rows ``1..m-1``.

    Each iteration costs the evaluations of the moved points (``m - 1`` at most) plus those of
    the local search; initialisation costs ``m`` (fewer with known start values).

    Parameters
    ----------
    m : int or "auto"
        Population size (paper: 10; ``"auto"``: :func:`optframe.sizing.population`).
    max_iter : int, None or "auto"
        Number of iterations (paper: 30; 100 for Trid(6) and Michalewicz(5); ``None``: 25 n;
        ``"auto"``: 25 n capped at ``share`` of the budget left, :func:`optframe.sizing.iterations`).
    share : float
        The budget share of ``max_iter="auto"``.
    target : float or None
        Stage target value: EM ends once its best value is ``<= target`` (stop reason ``"target"``).
    local_search : {"off", "best", "all"}
        Where Birbil & Fang's local search runs each iteration.
    delta : float
        Local-search step fraction ``delta``.
    lsiter : int
        Local-search trials per coordinate ``LSITER``.
    """

    population_param = "m"  # what a restart's ``grow`` multiplies (IPOP-style restarts)
    role = "global"
    stochastic = True
    needs_finite_bounds = True  # the chain refuses infinite bounds before the stage runs

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        p = self.params
        lower, upper = evaluator.lower, evaluator.upper
        n = evaluator.n
        m = population(n) if p.m == "auto" else p.m
        if p.max_iter == "auto":
            points = start.points
            known = 0 if points is None or len(points) == 0 or start.values is None else min(m, len(points))
            own = iterations(n, m, evaluator.remaining, p.share, ITERATIONS_PER_DIMENSION, first=m - known)
        else:
            own = p.max_iter if p.max_iter is not None else ITERATIONS_PER_DIMENSION * n
        cap = stopping.iteration_cap(own)
        X, f = initial_population(evaluator, start, m, rng)  # kept best first: X[0] is theta^best
        length = p.delta * float((upper - lower).max()) if p.local_search != "off" else 0.0
        for it in range(cap):
            if p.target is not None and f[0] <= p.target:
                return self._outcome("target", f"best f {f[0]:.6g} <= target {p.target:g} after {it} iterations", X, f)
            if p.local_search != "off":
                local_search(evaluator, X, f, rng, length, p.lsiter, p.local_search == "all")
                best_first(X, f)
            X = iterate(evaluator, X, f, rng)
            evaluator.iteration()
        if p.target is not None and f[0] <= p.target:
            return self._outcome("target", f"best f {f[0]:.6g} <= target {p.target:g} after {cap} iterations", X, f)
        return self._outcome("max_iter", f"{cap} iterations of {m} points", X, f)

    @staticmethod
    def _outcome(reason: str, message: str, X: np.ndarray, f: np.ndarray) -> Outcome:
        return Outcome(reason, message, population=X.copy(), population_f=f.copy())


def initial_population(
    evaluator: Evaluator, start: Start, m: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 5: ``m`` points, the given start points first (best first), the rest uniform in the box.

    Returns the population ``(m, n)`` and its values ``(m,)``; known start values are reused.
    """
    X = start.population(m, rng, evaluator.lower, evaluator.upper)
    ranked = start.ranked()
    if ranked.empty or ranked.values is None:
        f = evaluator.batch(X)
    else:
        known = np.asarray(ranked.values[:m], dtype=float)
        f = np.concatenate([known, evaluator.batch(X[known.size :])])
    best_first(X, f)
    return X, f


def best_first(X: np.ndarray, f: np.ndarray, candidate: int | None = None) -> None:
    """Swap the best point into row 0 in place (``candidate``: the only row that may beat row 0).

    EM keeps its population in this order so that the best point, which never moves, is
    ``X[0]`` and the moved points are the contiguous rows ``X[1:]``. Ties keep the incumbent.
    """
    k = int(f.argmin()) if candidate is None else candidate
    if f[k] < f[0]:
        X[0], X[k] = X[k].copy(), X[0].copy()  # (row copies: cheaper than fancy indexing here)
        f[0], f[k] = f[k], f[0]


def iterate(evaluator: Evaluator, X: np.ndarray, f: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Eqs. 6-8: charges, total forces and the move of every point but the best (row 0), then
    one batch evaluation of the moved points; returns the new population, best first again.

    ``f`` is updated in place. The arithmetic is the compiled :func:`_em_kernels.step`; a
    point with zero total force stays put and, like the best point, is not evaluated again.
    """
    m = len(X)
    lam = rng.random(m)  # one lambda ~ U(0, 1) per point, drawn for all (a fixed stream); lam[0] is unused
    Y, moved = np.empty(X.shape), np.empty(m - 1, dtype=np.int64)
    count = _em_kernels.step(X, f, lam, evaluator.lower, evaluator.upper, Y, moved)
    if count == m - 1:  # the usual case: rows 1..m-1, a view
        values = evaluator.batch(Y[1:])
        f[1:] = values
        best_first(Y, f, int(values.argmin()) + 1)
    elif count:  # rare: a point feels no force (its charge is 0, or the forces cancel)
        moved = moved[:count]
        values = evaluator.batch(Y[moved])
        f[moved] = values
        best_first(Y, f, int(moved[values.argmin()]))
    return Y


def local_search(
    evaluator: Evaluator,
    X: np.ndarray,
    f: np.ndarray,
    rng: np.random.Generator,
    length: float,
    lsiter: int,
    all_points: bool,
) -> None:
    """Birbil & Fang's ``Local(LSITER, delta)`` in place, on all points or only the best.

    Coordinate by coordinate: one random direction per point, then up to ``lsiter`` trial
    steps of random length ``lambda_2 * length``; a point stops trying the coordinate at its
    first improvement. The points still trying are evaluated together as one batch. The draws
    and evaluations are made here, in this order; each trial's arithmetic (the trial points,
    then the replacements) is compiled (:func:`_em_kernels.trial_points`, :func:`accept_trials`).
    """
    lower, upper = evaluator.lower, evaluator.upper
    m, n = X.shape
    selected = np.arange(m, dtype=np.int64) if all_points else np.array([int(f.argmin())], dtype=np.int64)
    for k in range(n):
        rows = selected.copy()  # the points still trying coordinate k (compacted by accept_trials)
        sign = np.where(rng.random(rows.size) > 0.5, 1.0, -1.0)
        count = rows.size
        for _ in range(lsiter):
            if count == 0:
                break
            r = rng.random(count)
            Y = np.empty((count, n))  # fresh each time: the objective may keep the batch it is given
            _em_kernels.trial_points(X, rows, sign, count, k, r, length, lower, upper, Y)
            fy = evaluator.batch(Y)
            count = _em_kernels.accept_trials(X, f, rows, sign, count, Y, fy)
