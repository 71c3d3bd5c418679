"""``sample``: one uniform sample of the box, handed on whole (the sampling step of MLSL).

Unlike ``random_search`` (which hands on nothing, so the next stage starts from the run's best
point), ``sample`` hands its points and values to the next stage as its population. A local
stage with basin memory after it (``sample(batch=20)>bobyqa(memory=True)``) then starts from
the best sample point that lies farther than the critical distance from every start or end
point at least as good of the run's earlier local searches: Rinnooy Kan & Timmer's multi-level
single linkage step (see :mod:`optframe.basins`), rather than a descent from the run's best
point again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping


@dataclass(frozen=True)
class SampleParams(Params):
    batch: int = param(20, "uniform points, evaluated as one array", low=1)


class Sample(Algorithm[SampleParams]):
    """One batch of uniform points in the box; hands them all on (with their values)."""

    role = "global"
    needs_finite_bounds = True

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        lower, upper = evaluator.lower, evaluator.upper
        X = lower + rng.random((self.params.batch, evaluator.n)) * (upper - lower)
        f = evaluator.batch(X)
        evaluator.iteration()
        return Outcome("max_iter", f"{len(X)} uniform points", X, np.asarray(f, dtype=float))
