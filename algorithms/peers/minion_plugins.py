"""The CEC-winning optimisers of minionpy (C++, with Python bindings) as optframe stages.

``minion:jso`` (jSO, Brest, Maucec & Boskovic 2017, second at CEC 2017), ``minion:lsrtde``
(L-SRTDE, Stanovov & Semenkin 2024, CEC 2024 winner), ``minion:nlshade_rsp`` (NL-SHADE-RSP,
Stanovov, Akhmedova & Semenkin 2021, CEC 2021), ``minion:arrde`` (ARRDE, Muzakka et al. 2025),
``minion:lshade`` (L-SHADE, Tanabe & Fukunaga 2014, CEC 2014), ``minion:j2020`` (Brest et al.
2020), ``minion:imode`` (IMODE, Sallam et al. 2020, CEC 2020) and ``minion:bipop_acmaes``
(BIPOP-aCMA-ES, Loshchilov, Schoenauer & Sebag 2013). They are the peers issue 23 measures the
default method against.

How it runs
    minion calls the objective with a whole generation (one ``evaluator.batch`` call, which is
    one iteration of the run) and stops on its own rules or when its evaluation budget is spent.
    Its budget is the evaluator's remaining one (the run's, or the stage's ``budget=`` cap), so
    the methods whose population shrinks with the spent budget (L-SHADE's linear reduction,
    jSO, L-SRTDE, ARRDE) follow the schedule the optframe run really has. minion may ask for a
    few evaluations past it; the evaluator cuts that batch at the budget and ends the run, as it
    does for every stage. A stop signal of the evaluator (budget, target, time, callback) crosses
    minion's C++ as a ``RuntimeError`` carrying only its text, so the objective keeps the signal
    and the stage raises it again: the run ends with its true reason.

Seeds and starts
    minion draws from its own generator, seeded with one integer drawn from the run's
    generator, so a seeded run is reproducible. The points handed over by a previous stage
    (``em>minion:jso``) join minion's initial population as ``x0``; without them minion
    initialises uniformly in the box. Points are projected onto the box before evaluation
    (the shared bound policy), which only removes rounding at a bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start
from optframe.bounds import project
from optframe.errors import BudgetExhausted, ParameterError, StopRun
from optframe.evaluator import Evaluator
from optframe.extras import require
from optframe.params import Params, param
from optframe.result import Stopping
from optframe.stages import capped_budget

#: minion's termination statuses -> optframe stop reasons (a spent budget or a stop signal of the
#: evaluator ends the run before minion can report it).
_REASONS = {
    "converged": "converged",
    "max_evaluations_reached": "budget",
    "max_iterations_reached": "max_iter",
    "callback_stopped": "stopped",
    "stagnated": "stalled",
}

#: The largest evaluation budget minion's C++ takes (an ``int``).
MAX_MINION_EVALS = 2**31 - 1


@dataclass(frozen=True)
class MinionParams(Params):
    population_size: int | None = param(
        None, "initial population size (None: the method's own rule, which depends on n)", low=4
    )
    max_evals: int | None = param(
        None, "the stage's own evaluation budget, exact, which minion plans with (None: what the run has left)", low=1
    )


class MinionAlgorithm(Algorithm[MinionParams]):
    """Base of the minionpy stages: ``algo`` names minion's method."""

    role = "global"
    stochastic = True
    requires: ClassVar[tuple[str, ...]] = ("minionpy",)
    algo: ClassVar[str] = ""

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        minionpy = require("minionpy", "minion", self.name)
        size = self.params.population_size
        options = None if size is None else {"population_size": size}
        with capped_budget(evaluator, self.params.max_evals) as outer:  # the exact cut applies to max_evals
            generation = _Generation(evaluator, outer)
            minimizer = minionpy.Minimizer(
                generation,
                [(float(lo), float(hi)) for lo, hi in zip(evaluator.lower, evaluator.upper, strict=True)],
                x0=None if start.points is None else start.points.tolist(),
                algo=self.algo,
                maxevals=self._budget(evaluator),
                seed=int(rng.integers(2**31 - 1)),
                options=options,
            )
            try:
                result = minimizer.optimize()
            except Exception:
                if generation.signal is None:  # minion's own failure, not a stop signal it carried
                    raise
                result = None
        return generation.finish(result, self.algo)

    def _budget(self, evaluator: Evaluator) -> int:
        """The evaluations minion plans with: what the evaluator has left (the run's budget, the
        stage's ``budget=`` or its ``max_evals``), which must be finite.
        """
        if evaluator.remaining == float("inf"):
            raise ParameterError(
                f"{self.name} plans its population schedule on its budget: give the run a budget "
                f"(max_evals) or the stage one ({self.name}(max_evals=N))"
            )
        return int(max(1, min(evaluator.remaining, MAX_MINION_EVALS)))


class _Generation:
    """The objective as minion calls it: one generation, one counted batch, one iteration."""

    def __init__(self, ev: Evaluator, outer: float):
        self.ev = ev
        self.outer = outer  # the enclosing budget: a budget stop below it is the stage's own max_evals
        self.last: tuple[np.ndarray, np.ndarray] | None = None
        self.signal: StopRun | None = None

    def __call__(self, X: Any, data: Any = None) -> list[float]:
        points = project(np.asarray(X, dtype=float).reshape(-1, self.ev.n), self.ev.lower, self.ev.upper)
        try:
            values = self.ev.batch(points)
            self.last = (points, values)
            self.ev.iteration()
        except StopRun as signal:  # kept, not swallowed: minion's C++ would turn it into text
            self.signal = signal
            raise
        return [float(v) for v in values]

    def finish(self, result: Any, algo: str) -> Outcome:
        """The stage's outcome once minion has returned ``result`` (None: it raised a stop signal):
        the stage's own ``max_evals`` spent, else the evaluator's stop signal raised again (one
        minion carried out as text, or caught and ended on), else minion's own status.
        """
        if isinstance(self.signal, BudgetExhausted) and self.ev.nfev < self.outer:
            return self.outcome("budget", f"minion {algo}: the stage's max_evals was spent")
        if self.signal is not None:
            raise self.signal.with_traceback(None)
        status = str(result.status)
        return self.outcome(_REASONS.get(status, "stopped"), f"minion {algo}: {result.message} ({status})")

    def outcome(self, reason: str, message: str) -> Outcome:
        """The stage's end: its last generation is handed on (the evaluator keeps the best point)."""
        if self.last is None:
            return Outcome(reason, message)
        return Outcome(reason, message, *self.last)


def _stage(algo: str, summary: str) -> type[MinionAlgorithm]:
    """One registered stage class per minion method (the family below)."""
    return type(algo, (MinionAlgorithm,), {"algo": algo, "__doc__": summary, "__module__": __name__})


#: The family registered as ``minion:<key>`` (entry point ``minion``).
FAMILY: dict[str, type[MinionAlgorithm]] = {
    "jso": _stage("jSO", "jSO (minionpy; Brest et al. 2017, second at CEC 2017): L-SHADE with weighted F"),
    "lsrtde": _stage("LSRTDE", "L-SRTDE (minionpy; Stanovov & Semenkin 2024, CEC 2024 winner)"),
    "nlshade_rsp": _stage("NLSHADE_RSP", "NL-SHADE-RSP (minionpy; Stanovov et al. 2021, CEC 2021 winner)"),
    "arrde": _stage("ARRDE", "ARRDE (minionpy; Muzakka et al. 2025): adaptive restart-refine DE"),
    "lshade": _stage("LSHADE", "L-SHADE (minionpy; Tanabe & Fukunaga 2014, CEC 2014 winner)"),
    "j2020": _stage("j2020", "j2020 (minionpy; Brest, Maucec & Boskovic 2020)"),
    "imode": _stage("IMODE", "IMODE (minionpy; Sallam et al. 2020, CEC 2020 winner)"),
    "bipop_acmaes": _stage("BIPOP_aCMAES", "BIPOP-aCMA-ES (minionpy; Loshchilov et al. 2013)"),
}
