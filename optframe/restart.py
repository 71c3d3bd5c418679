"""Restarts: a stage or a group of stages repeated until the run's budget, target or time ends.

In a spec a ``*`` after a stage or a parenthesised group makes it a :class:`Restart`::

    cma*                      CMA-ES restarted until the budget is spent
    cma*(grow=2)>bfgs         IPOP: the population doubles at every restart, then BFGS
    (em(m=20)>bfgs)*          the whole hybrid again and again, each time from a fresh population
    (random_search(max_iter=1)>bobyqa(memory=True))*(grow_budget=1.5)
                              MLSL-like: a sample, a local search away from known basins, ...

Each run of the body (a *restart*) gets a fresh random stream spawned from the run's
generator (``Generator.spawn``, i.e. from the run's ``SeedSequence``), so a run is reproducible
from its seed and restarts do not share draws. Every stage of every restart is one entry of
``Result.stages`` (its message starts with ``restart i:``), with its own slice of the trace,
and callbacks see the stage name with ``#i`` appended.

Growth per restart (Auger & Hansen 2005, "A restart CMA evolution strategy with increasing
population size", CEC 2005: IPOP doubles the population at each restart):

* ``grow``: the population parameter of the body's first stage that has one (the class
  attribute ``population_param``, e.g. ``m`` for EM, or the option ``grow_param``) is multiplied
  by ``grow ** i`` at restart ``i`` (counting from 0); without that attribute a parameter
  named ``popsize``, ``population`` or ``m`` is taken;
* ``budget`` and ``grow_budget``: restart ``i`` may spend ``budget * grow_budget ** i``
  evaluations (exactly; the evaluator cuts at the cap), and the loop goes on after it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import sizing
from .algorithm import Algorithm, Outcome, Start
from .errors import ParameterError, SpecError
from .params import Params, param
from .result import Result
from .stages import Chain, CompositeStage, RunContext, capped_budget, ends_enclosing, run_items

#: Parameter names taken for the population when a stage declares no ``population_param``
#: (pycma's and scipy's ``popsize``, NLopt's ``population``, EM's ``m``).
POPULATION_NAMES = ("popsize", "population", "m")


@dataclass(frozen=True)
class RestartParams(Params):
    restarts: int | None = param(None, "runs of the body (None: until the run's budget, target or time limit)", low=1)
    grow: float = param(1.0, "factor on the body's population size per restart (IPOP-CMA-ES: 2)", low=1)
    grow_param: str | None = param(None, "the parameter `grow` multiplies (None: the first stage's population_param)")
    max_population: int | None = param(None, "the largest population `grow` may reach (None: no limit)", low=1)
    budget: int | None = param(None, "evaluations of the first run of the body (None: no cap per run)", low=1)
    grow_budget: float = param(1.0, "factor on `budget` per restart", low=1)
    start: Literal["fresh", "best"] = param(
        "fresh",
        "where restarts after the first start: fresh (nothing, or a uniform point for a local "
        "first stage) or best (the best point of the run so far)",
    )


class Restart(CompositeStage[RestartParams]):
    """A chain (the body) run again and again on the run's evaluator; see the module docstring."""

    name = "restart"

    def __init__(self, body: Chain, params: RestartParams | None = None, **kwargs: Any):
        if not isinstance(body, Chain):
            raise TypeError(f"a restart's body must be a Chain, got {type(body).__name__}")
        super().__init__(params, **kwargs)
        self.body = body
        first = body.stages[0]
        # a restart takes its body's role and bounds rule per instance (the ClassVars are the
        # class defaults); mypy forbids assigning a ClassVar through an instance
        self.role = first.role  # type: ignore[misc]
        self.needs_finite_bounds = first.needs_finite_bounds  # type: ignore[misc]
        self.stochastic = True  # type: ignore[misc]
        p = self.params
        self._grown_at = self._population_stage(p.grow_param) if p.grow > 1 or p.grow_param else None

    @property
    def spec(self) -> str:
        inner = self.body.spec
        single = len(self.body.stages) == 1 and not isinstance(self.body.stages[0], CompositeStage)
        unit = inner if single and "*" not in inner else f"({inner})"
        changed = [
            f"{f.name}={getattr(self.params, f.name)!r}"
            for f in dataclasses.fields(self.params)
            if getattr(self.params, f.name) != f.default
        ]
        return f"{unit}*({', '.join(changed)})" if changed else f"{unit}*"

    def _population_stage(self, name: str | None) -> tuple[int, str, Any]:
        """(stage index, parameter name, base value) of the population that ``grow`` multiplies."""
        for i, stage in enumerate(self.body.stages):
            key = (
                name
                or getattr(stage, "population_param", None)
                or next((k for k in POPULATION_NAMES if hasattr(stage.params, k)), None)
            )
            if key is None or not hasattr(stage.params, key):
                continue
            base = getattr(stage.params, key)
            if base is not None and base != "auto" and (isinstance(base, bool) or not isinstance(base, int)):
                raise SpecError(
                    f"({self.body.spec})*: grow multiplies {stage.name}'s {key}, which is {base!r}; "
                    f"give {key} as an integer, None or 'auto'"
                )
            return i, key, base
        what = repr(name) if name else "one (set grow_param=... to name it)"
        raise SpecError(f"({self.body.spec})*: grow needs a population parameter, and no stage of the body has {what}")

    def body_at(self, i: int, n: int) -> Chain:
        """The body of restart ``i`` (from 0) on an ``n``-dimensional problem, its population
        grown by ``grow ** i``. A population left at ``None`` (the stage's default) is taken to be
        CMA-ES's ``4 + floor(3 ln n)``, one at ``"auto"`` to be :func:`optframe.sizing.population`.
        """
        if self._grown_at is None or i == 0:
            return self.body
        index, key, base = self._grown_at
        if base is None:
            base = sizing.population(n, floor=2)
        elif base == "auto":
            base = sizing.population(n)
        stage = self.body.stages[index]
        grown = int(round(base * self.params.grow**i))
        size = grown if self.params.max_population is None else min(grown, self.params.max_population)
        stages = list(self.body.stages)
        stages[index] = stage.configured(**{key: size})  # the same class and name, one parameter grown
        return Chain(stages, options=self.body.options)

    def budget_at(self, i: int) -> int | None:
        p = self.params
        return None if p.budget is None else max(1, int(round(p.budget * p.grow_budget**i)))

    def run_in(
        self, run: RunContext, start: Start, rng: np.random.Generator
    ) -> tuple[Outcome | None, list[Result], bool]:
        ev, p = run.evaluator, self.params
        if p.restarts is None and math.isinf(ev.remaining) and ev.max_time is None:
            raise ParameterError(f"{self.spec} never stops by itself: give max_evals or max_time, or restarts=...")
        results: list[Result] = []
        outcome: Outcome | None = None
        tag, i = run.tag, 0
        while p.restarts is None or i < p.restarts:
            stream = rng.spawn(1)[0]
            begin = self._start_of(i, start, ev, stream)
            nfev0 = ev.nfev
            run.tag = f"{tag}#{i + 1}"
            try:
                with capped_budget(ev, self.budget_at(i)) as outer:
                    outcome, made, stopped, _ = run_items(self.body_at(i, ev.n), run, begin, stream)
            finally:
                run.tag = tag
            for r in made:
                r.message = f"restart {i + 1}: {r.message}"
            results.extend(made)
            if stopped and ends_enclosing(made[-1], ev, outer):
                return None, results, True
            i += 1
            if ev.nfev == nfev0:  # the body evaluated nothing (e.g. every start near a known basin): so would the next
                break
        done = f"{i} run{'s' if i != 1 else ''} of {self.body.spec}"
        return Outcome(results[-1].stop_reason if results else "converged", done), results, False

    def _start_of(self, i: int, start: Start, ev: Any, rng: np.random.Generator) -> Start:
        """The first run starts where the restart was given; later ones fresh or at the best point."""
        if i == 0:
            begin = start
        elif self.params.start == "best" and ev.best_x is not None:
            begin = Start(ev.best_x[None, :], np.array([ev.best_f]))
        else:
            begin = Start()
        first: Algorithm = self.body.stages[0]
        if begin.empty and first.role == "local" and np.all(np.isfinite(ev.lower)) and np.all(np.isfinite(ev.upper)):
            begin = Start((ev.lower + rng.random(ev.n) * (ev.upper - ev.lower))[None, :])  # a random multistart
        return begin
