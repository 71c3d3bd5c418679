"""Pure random search: the baseline every global method must beat."""

from __future__ import annotations

import math

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start
from optframe.bounds import require_finite
from optframe.errors import ParameterError
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping
from dataclasses import dataclass


@dataclass(frozen=True)
class RandomSearchParams(Params):
    batch: int = param(100, "points sampled (and evaluated as one array) per iteration", low=1)
    max_iter: int | None = param(None, "iteration cap (batches); None: until the budget or time runs out", low=1)


class RandomSearch(Algorithm):
    """Pure random search: uniform samples in the box, best one kept.

    Start points, when given, are evaluated first (unless their values are known). Each
    iteration draws ``batch`` points uniformly in the box and evaluates them as one array.
    """

    name = "random_search"
    Params = RandomSearchParams
    role = "global"

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        lower, upper = evaluator.lower, evaluator.upper
        require_finite(lower, upper, self.name)
        cap = stopping.iteration_cap(self.params.max_iter)
        if cap is None and math.isinf(evaluator.remaining) and evaluator.max_time is None:
            raise ParameterError(f"{self.name} never stops by itself: give max_evals, max_time or max_iter")
        if not start.empty and start.values is None:
            evaluator.batch(start.points)
        it = 0
        while cap is None or it < cap:
            X = lower + rng.random((self.params.batch, evaluator.n)) * (upper - lower)
            evaluator.batch(X)
            evaluator.iteration()
            it += 1
        return Outcome("max_iter", f"{it} iterations of {self.params.batch} points")
