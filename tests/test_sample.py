"""The ``sample`` stage: one uniform batch, handed on whole (MLSL's sampling step)."""

from __future__ import annotations

import numpy as np

import optframe
from optframe import Stopping

from support import Recorder


def _problem():
    rec = Recorder(lambda X: np.sum((X - 0.7) ** 2, axis=1))
    return optframe.FunctionProblem(rec.fun, [(-1.0, 2.0)] * 3, vectorized=True, name="t", f_star=0.0), rec


def test_sample_hands_its_best_point_to_the_next_stage():
    problem, rec = _problem()
    r = optframe.make_algorithm("sample(batch=7)>bobyqa(budget=30)").run(
        problem, seed=1, stopping=Stopping(max_evals=500)
    )
    pts = rec.all_points
    first = pts[:7]
    assert len(rec.points[0]) == 7 and np.all((first >= -1) & (first <= 2))
    vals = np.sum((first - 0.7) ** 2, axis=1)
    assert np.allclose(pts[7], first[np.argmin(vals)])  # BOBYQA starts at the sample's best point
    assert r.nfev == rec.nfev <= 37


def test_with_basin_memory_the_next_search_starts_from_the_best_new_sample_point():
    from optframe.basins import BasinMemory

    problem, rec = _problem()
    r = optframe.make_algorithm("bobyqa(memory=True)>sample(batch=50)>bobyqa(memory=True, budget=40)").run(
        problem, seed=2, stopping=Stopping(max_evals=2000)
    )
    first, sample, last = r.stages
    pts = rec.all_points
    f = np.sum((pts - 0.7) ** 2, axis=1)
    # MLSL's test, independently: the first search's end is remembered (it started from nothing
    # handed over, so there is no start point to remember)
    memory = BasinMemory(np.full(3, -1.0), np.full(3, 2.0))
    end = int(np.argmin(f[: first.nfev]))
    memory.add(pts[end], f[end])
    X, fX = pts[first.nfev : first.nfev + 50], f[first.nfev : first.nfev + 50]
    new = [i for i in np.argsort(fX, kind="stable") if memory.is_new(X[i], first.nfev + 50, fX[i])]
    assert new, "the test needs a sample point outside the critical distance"
    assert last.nfev > 0 and np.allclose(pts[first.nfev + 50], X[new[0]])
    assert r.nfev == rec.nfev
