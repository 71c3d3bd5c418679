"""The evaluator's record of the best point: the run's best, the scope best and the trace.

:class:`BestRecord` is the part of :class:`~optframe.evaluator.Evaluator` that sees every
value after it is counted: it applies the non-finite policy (see the evaluator's module
docstring), keeps the best point of the run and of the current scope, records ``(nfev, best
f)`` at every improvement in evaluation order (so first-hit counts, ERT and runtime ECDFs are
exact for population methods too), and raises the target signal. It is a base class of the
evaluator, not an object it owns, because these methods run once per evaluated batch: an
extra attribute lookup per call would show in the evaluator's overhead benchmarks.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from .errors import NonFiniteStop, StopRun, TargetReached, format_point
from .problem import Problem

_SMALL_N = 32  # up to this many values a Python loop finds a batch's records faster than numpy


class BestRecord(ABC):
    """Best point, scope best and trace of one run (state on the evaluator itself)."""

    problem: Problem
    nfev: int
    target: float
    nonfinite: str

    def _start_record(self) -> None:
        self.best_x: np.ndarray | None = None
        self.best_f = math.inf
        # The scope best: the best point since begin_scope() (the whole run by default); it lets
        # a chain refine several start points on one evaluator and keep each one's best.
        self.scope_x: np.ndarray | None = None
        self.scope_f = math.inf
        self._trace_nfev: list[int] = []
        self._trace_f: list[float] = []

    @abstractmethod
    def _stop(self, signal: StopRun) -> StopRun:
        """Latch ``signal`` and return it to be raised (the evaluator's)."""

    @property
    def trace_length(self) -> int:
        """The number of improvements recorded (rows of :attr:`trace`)."""
        return len(self._trace_f)

    @property
    def trace(self) -> np.ndarray:
        """``(m, 2)`` array of ``(nfev, best f)`` at every improvement of the best value."""
        if not self._trace_f:
            return np.empty((0, 2))
        return np.column_stack([np.asarray(self._trace_nfev, dtype=float), np.asarray(self._trace_f)])

    def begin_scope(self) -> None:
        """Start tracking a separate best point (``scope_x``, ``scope_f``) from now on."""
        self.scope_x, self.scope_f = None, math.inf

    def _settle(self, x: np.ndarray, f: float) -> float:
        """The value of the point just counted, through the policy: NaN or -inf stops the run
        (or becomes +inf), and a new best is recorded at the current count.
        """
        if f != f or f == -math.inf:
            f = self._nonfinite_value(x, f)
        if f < self.scope_f:
            self._improve(x, f, self.nfev)
        return f

    def _improve(self, x: np.ndarray, f: float, count: int) -> None:
        """A new best of the current scope, and perhaps of the whole run (scope_f >= best_f)."""
        if self._record(x, f, count) and f <= self.target:
            raise self._stop(TargetReached(f"target f <= {self.target!r} reached"))

    def _record(self, x: np.ndarray, f: float, count: int) -> bool:
        """Record a new scope best; returns whether it is also a new best of the run."""
        self.scope_f = f
        self.scope_x = x.copy()
        if f >= self.best_f:
            return False
        self.best_f = f
        self.best_x = self.scope_x
        self._trace_nfev.append(count)
        self._trace_f.append(f)
        return True

    def _record_batch(self, X: np.ndarray, values: np.ndarray, first_count: int) -> np.ndarray:
        """Update the best point from a batch whose first point was evaluation ``first_count + 1``."""
        i = int(values.argmin())  # argmin returns the first NaN when there is one
        v = float(values[i])
        if v != v or v == -math.inf:
            values, i = self._nonfinite_batch(X, values, first_count)
            v = float(values[i])
        if v < self.scope_f:
            if i and v < self.best_f:
                self._improve_earlier(X[:i], values[:i], first_count)
            self._improve(X[i], v, first_count + i + 1)
        return values

    def _improve_earlier(self, X: np.ndarray, values: np.ndarray, first_count: int) -> None:
        """Record the points before a batch's best that already improved the run's best, in
        evaluation order, so that first-hit counts (and so ERT and runtime ECDFs) are exact
        for population methods too. The batch's best is recorded after them and raises the
        target signal if any of them reached it.
        """
        if values.size > _SMALL_N:  # a record is a value below every earlier one and the run's best
            prior = np.minimum(self.best_f, np.concatenate(([math.inf], np.minimum.accumulate(values)[:-1])))
            records = np.flatnonzero(values < prior).tolist()
        else:  # a few Python comparisons cost less than the five numpy calls above
            records, best = [], self.best_f
            for j, v in enumerate(values.tolist()):
                if v < best:
                    records.append(j)
                    best = v
        for j in records:
            self._record(X[j], float(values[j]), first_count + j + 1)

    def _nonfinite_batch(self, X: np.ndarray, values: np.ndarray, first_count: int) -> tuple[np.ndarray, int]:
        """Apply the policy to a batch holding NaN or -inf: keep its best finite point, then stop or go on."""
        bad = np.isnan(values) | (values == -math.inf)
        clean = np.where(bad, math.inf, values)
        i = int(clean.argmin())
        stop = self.nonfinite == "stop" or bool((values == -math.inf).any())
        if stop:
            if clean[i] < self.scope_f:
                self._improve(X[i], float(clean[i]), first_count + i + 1)
            # the first value that stops the run: under "inf" a NaN before it only becomes +inf
            stops = bad if self.nonfinite == "stop" else values == -math.inf
            j = int(np.flatnonzero(stops)[0])
            self._nonfinite_value(X[j], float(values[j]))
        return clean, i

    def _nonfinite_value(self, x: np.ndarray, f: float) -> float:
        """NaN or -inf at ``x``: +inf under ``nonfinite="inf"`` (NaN only), else end the run."""
        if self.nonfinite == "inf" and f != -math.inf:
            return math.inf
        message = f"{self.problem.name}: objective returned {f} at x = {format_point(x)}"
        raise self._stop(NonFiniteStop(message, x.copy(), f))
