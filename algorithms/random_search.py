"""Pure random search: the baseline every global method must beat."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, require_stop_rule
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping


@dataclass(frozen=True)
class RandomSearchParams(Params):
    batch: int = param(100, "points sampled (and evaluated as one array) per iteration", low=1)
    max_iter: int | None = param(None, "iteration cap (batches); None: until the budget or time runs out", low=1)


class RandomSearch(Algorithm[RandomSearchParams]):
    """Pure random search: uniform samples in the box, best one kept.

    Start points, when given, are evaluated first (unless their values are known). Each
    iteration draws ``batch`` points uniformly in the box and evaluates them as one array.
    """

    role = "global"

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        lower, upper = evaluator.lower, evaluator.upper
        cap = stopping.iteration_cap(self.params.max_iter)
        require_stop_rule(evaluator, self.name, cap)  # (finite bounds: checked by the chain)
        if start.points is not None and len(start.points) and start.values is None:
            evaluator.batch(start.points)
        it = 0
        while cap is None or it < cap:
            X = lower + rng.random((self.params.batch, evaluator.n)) * (upper - lower)
            evaluator.batch(X)
            evaluator.iteration()
            it += 1
        return Outcome("max_iter", f"{it} iterations of {self.params.batch} points")
