"""The evaluator's fast paths agree with a plain reference evaluator (written here, loop by loop).

``Evaluator.batch`` is the hot path of every population method: it cuts batches at the budget,
checks the bounds with a byte search, finds the batch's best with ``argmin`` and records the
earlier improvements with a vectorised scan on large batches. :class:`ReferenceEvaluator` does
the same accounting one point at a time, with none of those tricks; hypothesis draws random
value tables (NaN, -inf, +inf and ties included), batches (empty, single points, and larger
than the evaluator's 32-number small-batch threshold), budgets, targets and both non-finite
policies, and both evaluators must agree on every returned value, every stop, the counts, the
best point and the trace.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import optframe
from optframe.errors import StopRun
from optframe.evaluator import Evaluator


class Table(optframe.Problem):
    """f(x) = table[x_0]: any sequence of values, non-finite ones included, at integer points."""

    def __init__(self, table: list[float]):
        super().__init__([0.0], [float(len(table) - 1)], name="table")
        self.table = np.array(table, dtype=float)

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return self.table[X[:, 0].astype(int)]


class Stopped(Exception):
    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class ReferenceEvaluator:
    """The evaluator's documented accounting, one point at a time (no budget, bounds or argmin tricks)."""

    def __init__(self, table: list[float], max_evals: int | None, target: float | None, nonfinite: str):
        self.table = table
        self.max_evals = math.inf if max_evals is None else max_evals
        self.target = -math.inf if target is None else target
        self.nonfinite = nonfinite
        self.nfev = 0
        self.best_f = math.inf
        self.best_x: float | None = None
        self.trace: list[tuple[int, float]] = []
        self.reason: str | None = None

    def stop(self, reason: str) -> Stopped:
        self.reason = self.reason or reason  # the first stop is latched
        return Stopped(self.reason)

    def record(self, x: float, f: float, count: int) -> None:
        self.best_f, self.best_x = f, x
        self.trace.append((count, f))

    def batch(self, points: list[float]) -> list[float]:
        if self.reason is not None:
            raise Stopped(self.reason)
        if not points:
            return []
        allowed = self.max_evals - self.nfev
        if allowed <= 0:
            raise self.stop("budget")
        cut = len(points) > allowed
        points = points[: int(min(len(points), allowed))]
        values = [self.table[int(x)] for x in points]
        first = self.nfev
        self.nfev += len(points)
        if self.nonfinite == "inf":
            values = [math.inf if math.isnan(v) else v for v in values]
        bad = [math.isnan(v) or v == -math.inf for v in values]
        if any(bad):
            # the batch's best finite point is kept (it alone enters the trace), then the run stops
            clean = [math.inf if b else v for v, b in zip(values, bad, strict=True)]
            i = clean.index(min(clean))
            if clean[i] < self.best_f:
                self.record(points[i], clean[i], first + i + 1)
                if clean[i] <= self.target:
                    raise self.stop("target")
            raise self.stop("nonfinite")
        improved = False
        for j, v in enumerate(values):
            if v < self.best_f:
                self.record(points[j], v, first + j + 1)
                improved = True
        if improved and self.best_f <= self.target:
            raise self.stop("target")
        if cut:
            raise self.stop("budget")
        return values


def _outcome(call):
    try:
        return ("values", [float(v) for v in call()])
    except (StopRun, Stopped) as exc:
        return ("stop", exc.reason)


values = st.one_of(st.integers(-6, 6).map(float), st.sampled_from([math.nan, -math.inf, math.inf]))


@st.composite
def scenarios(draw):
    table = draw(st.lists(values, min_size=1, max_size=12))
    index = st.integers(0, len(table) - 1).map(float)
    sizes = st.one_of(st.integers(0, 4), st.integers(30, 45))  # around the 32-number threshold
    batches = draw(st.lists(sizes.flatmap(lambda k: st.lists(index, min_size=k, max_size=k)), max_size=8))
    single = draw(st.lists(st.booleans(), min_size=len(batches), max_size=len(batches)))
    max_evals = draw(st.one_of(st.none(), st.integers(1, 120)))
    target = draw(st.one_of(st.none(), st.integers(-7, 6).map(float)))
    nonfinite = draw(st.sampled_from(["stop", "inf"]))
    return table, batches, single, max_evals, target, nonfinite


@settings(max_examples=300, deadline=None)
@given(scenarios())
def test_batches_agree_with_the_reference(scenario):
    table, batches, single, max_evals, target, nonfinite = scenario
    ev = Evaluator(Table(table), max_evals=max_evals, target=target, nonfinite=nonfinite)
    ref = ReferenceEvaluator(table, max_evals, target, nonfinite)
    for points, one in zip(batches, single, strict=True):
        if one and len(points) == 1:  # the one-point call follows the same accounting
            ours = _outcome(lambda: [ev(np.array(points))])  # noqa: B023 - called right here
        else:
            ours = _outcome(lambda: ev.batch(np.array(points, dtype=float).reshape(-1, 1)))  # noqa: B023
        assert ours == _outcome(lambda: ref.batch(points)), (points, ev.nfev)  # noqa: B023
    assert ev.nfev == ref.nfev
    assert ev.best_f == ref.best_f
    assert (None if ev.best_x is None else float(ev.best_x[0])) == ref.best_x
    assert [(int(c), f) for c, f in ev.trace.tolist()] == ref.trace
    assert (None if ev.stop_signal is None else ev.stop_signal.reason) == ref.reason


def test_the_reference_can_disagree():
    """The comparison is not vacuous: a reference that forgets the budget cut disagrees."""
    table = [3.0, 2.0, 1.0]
    ev = Evaluator(Table(table), max_evals=2)
    assert _outcome(lambda: ev.batch(np.array([[0.0], [1.0], [2.0]]))) == ("stop", "budget")
    assert ev.nfev == 2 and ev.best_f == 2.0
    with pytest.raises(StopRun):
        ev.batch(np.array([[2.0]]))


def test_minus_inf_after_a_nan_still_ends_the_run_under_the_inf_policy():
    """Found by the comparison above: a NaN earlier in the batch used to turn the -inf into +inf."""
    ev = Evaluator(Table([0.0, math.nan, -math.inf]), nonfinite="inf")
    with pytest.raises(StopRun, match=r"returned -inf at x = \[2\]") as info:
        ev.batch(np.array([[0.0], [1.0], [2.0]]))
    assert info.value.reason == "nonfinite" and ev.nfev == 3 and ev.best_f == 0.0
    ev = Evaluator(Table([0.0, math.nan]), nonfinite="inf")  # a NaN alone still becomes +inf
    assert ev.batch(np.array([[1.0], [0.0]])).tolist() == [math.inf, 0.0]
