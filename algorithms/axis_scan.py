"""Axis scan: coordinate search with a global grid along each axis, then a bounded Brent polish."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from optframe.algorithm import Algorithm, Outcome, Start, start_point
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping


@dataclass(frozen=True)
class AxisScanParams(Params):
    grid: int | None = param(None, "grid points per axis (None: from the budget, see AxisScan)", low=3)
    max_iter: int = param(2, "sweeps over all coordinates", low=1)
    share: float = param(
        0.1, "with grid=None: the share of the budget left one sweep may spend", low=0, high=1, low_open=True
    )
    polish: int = param(20, "evaluations of each bounded Brent search around a grid minimum", low=0)
    candidates: int = param(3, "grid minima polished per axis (the best ones of the grid's local minima)", low=1)
    ftol: float = param(1e-12, "stop when a sweep lowers f by <= ftol * max(1, |f|)", low=0)


class AxisScan(Algorithm[AxisScanParams]):
    """Axis scan: for each coordinate in turn, a uniform grid across its whole range (one batch),
    the best grid point kept, then a bounded Brent search between its grid neighbours.

    The grid makes each 1-D search global, unlike a descent or a Brent search alone: on a
    separable function (``f = sum_i g_i(x_i)``, Rastrigin, Schwefel, Michalewicz, step-like
    functions) one sweep finds the global minimum of every ``g_i`` up to the grid's resolution,
    whatever the number of local minima along the axis; on other functions it is a coordinate
    descent that cannot get stuck in a 1-D local minimum coarser than the grid. It needs a
    finite box.

    Sizing: ``grid=None`` takes ``G = (share * remaining / max_iter) / n - polish`` points per
    axis, within [8, 64], so a sweep costs about ``share`` of the budget left. Stopping:
    ``max_iter`` sweeps, or a sweep that lowers ``f`` by at most ``ftol * max(1, |f|)``.
    """

    role = "local"
    stochastic = False
    needs_finite_bounds = True  # the chain refuses infinite bounds before the stage runs

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        p = self.params
        n = evaluator.n
        x = start_point(evaluator, start)
        fx = evaluator(x) if start.values is None else float(np.min(start.values))
        grid = p.grid if p.grid is not None else self._grid(evaluator.remaining, n)
        cap = stopping.iteration_cap(p.max_iter) or p.max_iter
        for sweep in range(cap):
            before = fx
            for i in range(n):
                x, fx = self._axis(evaluator, x, fx, i, grid)
            evaluator.iteration()
            if before - fx <= p.ftol * max(1.0, abs(fx)):
                return Outcome("ftol", f"sweep {sweep + 1} lowered f by {before - fx:.3g}", x[None, :], np.array([fx]))
        return Outcome("max_iter", f"{cap} sweeps of {grid} grid points per axis", x[None, :], np.array([fx]))

    def _grid(self, remaining: float, n: int) -> int:
        p = self.params
        if not np.isfinite(remaining):
            return 64
        per_axis = p.share * remaining / p.max_iter / n - p.polish
        return int(min(64, max(8, per_axis)))

    def _axis(self, ev: Evaluator, x: np.ndarray, fx: float, i: int, grid: int) -> tuple[np.ndarray, float]:
        lo, hi = float(ev.lower[i]), float(ev.upper[i])
        if hi <= lo:
            return x, fx
        t = np.linspace(lo, hi, grid)
        X = np.repeat(x[None, :], grid, axis=0)
        X[:, i] = t
        values = ev.batch(X)
        j = int(np.argmin(values))
        if values[j] < fx:
            x, fx = X[j].copy(), float(values[j])
        if self.params.polish == 0:
            return x, fx
        trial = x.copy()

        def along(s: float) -> float:
            trial[i] = min(max(s, lo), hi)
            return ev(trial)

        # the grid's best local minima: the global one along the axis may sit in a narrow basin
        # whose grid point is up its wall, so a few candidates are polished, not only the best
        for j in _grid_minima(values, self.params.candidates):
            res = minimize_scalar(
                along,
                bounds=(t[max(j - 1, 0)], t[min(j + 1, grid - 1)]),
                method="bounded",
                options={"maxiter": self.params.polish, "xatol": 1e-12 * max(1.0, hi - lo)},
            )
            if res.fun < fx:
                x = x.copy()
                x[i] = min(max(float(res.x), lo), hi)
                fx = float(res.fun)
        return x, fx


def _grid_minima(values: np.ndarray, k: int) -> list[int]:
    """Indices of the ``k`` lowest local minima of a 1-D grid of values (ends included)."""
    left = np.concatenate(([np.inf], values[:-1]))
    right = np.concatenate((values[1:], [np.inf]))
    minima = np.flatnonzero((values <= left) & (values <= right))
    lowest: list[int] = minima[np.argsort(values[minima], kind="stable")][:k].tolist()
    return lowest
