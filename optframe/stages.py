"""A :class:`Chain` of stages and how its stages run on one shared evaluator.

:class:`Chain` is data (configured algorithms and their chain options) and the run driver
(:meth:`Chain.run`); building one from a spec string is :mod:`optframe.assemble`, and
:mod:`optframe.chain` gathers the public names. :func:`run_items` runs a chain's stages in
order in a :class:`RunContext` (the evaluator, the stopping rules and the basin memory the
stages share), handing each stage's population or best point to the next. :func:`run_stage`
runs one stage under its chain options (:class:`StageOptions`: ``top``, ``budget``,
``memory``): it applies the stage's own budget cap, turns a stop signal into the stage's stop
reason (the evaluator's latched signal wins over what a plugin returns) and builds the stage's
:class:`~optframe.result.Result`, judged by :func:`judge`. A :class:`CompositeStage` (a restart
loop, a portfolio) runs stages of its own through the same functions.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .algorithm import Algorithm, Outcome, P, Start
from .basins import DEFAULT_SIGMA, BasinMemory
from .bounds import require_finite
from .errors import BudgetExhausted, CallbackStop, SpecError, StopRun, TargetReached, TimeLimitReached
from .evaluator import Evaluator
from .multistart import Refined, multistart, new_starts, remember
from .problem import Problem
from .result import IterationInfo, Result, Stopping
from .seeding import SeedLike, make_rng

_SIGNALS = {"budget": BudgetExhausted, "target": TargetReached, "time": TimeLimitReached, "callback": CallbackStop}

#: Stage options read by the chain, never passed to the algorithm (reserved parameter names).
CHAIN_OPTIONS = ("top", "budget", "memory")


@dataclass(frozen=True)
class StageOptions:
    """The chain options of one stage (see the module docstring)."""

    top: int | None = None
    budget: int | None = None
    memory: float | None = None  # MLSL's sigma; None: no basin memory

    @classmethod
    def parse(cls, who: str, top: Any = None, budget: Any = None, memory: Any = None) -> StageOptions:
        for key, v in (("top", top), ("budget", budget)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1):
                raise SpecError(f"{who}: {key} must be a positive integer, got {v!r}")
        if memory is True:
            memory = DEFAULT_SIGMA
        elif memory is False:
            memory = None
        elif memory is not None and (
            isinstance(memory, bool) or not isinstance(memory, (int, float)) or not memory > 0
        ):
            raise SpecError(f"{who}: memory must be True, False or a positive sigma, got {memory!r}")
        return cls(
            None if top is None else int(top),
            None if budget is None else int(budget),
            None if memory is None else float(memory),
        )

    def render(self) -> list[str]:
        out = []
        if self.top is not None:
            out.append(f"top={self.top}")
        if self.budget is not None:
            out.append(f"budget={self.budget}")
        if self.memory is not None:
            out.append("memory=True" if self.memory == DEFAULT_SIGMA else f"memory={self.memory!r}")
        return out


@dataclass
class RunContext:
    """What the stages of one run share: the evaluator, the stopping rules, the basin memory."""

    evaluator: Evaluator
    stopping: Stopping
    success_atol: float | None = None
    tag: str = ""  # appended to stage names in callbacks (the restart number, e.g. "#3")
    memories: dict[float, BasinMemory] = field(default_factory=dict)

    def memory(self, sigma: float) -> BasinMemory:
        """The run's basin memory (one per sigma, shared by every stage that asks)."""
        if sigma not in self.memories:
            self.memories[sigma] = BasinMemory(self.evaluator.lower, self.evaluator.upper, sigma)
        return self.memories[sigma]


class CompositeStage(Algorithm[P]):
    """A stage that runs stages of its own on the run's evaluator (a restart loop, a portfolio).

    Subclasses implement :meth:`run_in`, which returns every stage result it made; the chain
    lists them all in ``Result.stages``. :meth:`run` makes it usable as a plain algorithm too.
    """

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        outcome, results, stopped = self.run_in(RunContext(evaluator, stopping), start, rng)
        if stopped and results:  # the signal that ended an inner stage ends this one too
            reason = results[-1].stop_reason
            signal = _SIGNALS.get(reason, StopRun)(results[-1].message)
            signal.reason = reason
            raise signal
        return outcome if outcome is not None else Outcome(results[-1].stop_reason if results else "converged")

    @abc.abstractmethod
    def run_in(
        self, run: RunContext, start: Start, rng: np.random.Generator
    ) -> tuple[Outcome | None, list[Result], bool]:
        """Run on ``run.evaluator`` from ``start``; return (outcome, stage results, stopped)."""


def stage_spec(algorithm: Algorithm, options: StageOptions) -> str:
    """The spec of one stage with its chain options, e.g. ``lm(top=8)`` (it runs again as written)."""
    extra = options.render()
    inner = algorithm.spec
    if not extra:
        return inner
    if inner.endswith(")"):
        return f"{inner[:-1]}, {', '.join(extra)})"
    return f"{inner}({', '.join(extra)})"


class Chain:
    """Stages run in order on one shared evaluator. Build one from a spec with
    :func:`optframe.assemble.build_chain` (or :func:`optframe.make_algorithm`).

    ``tops[i] = k`` makes stage ``i`` a multi-start stage: it runs once from each of the ``k``
    best points handed over by the previous stage (spec option ``top=k``, e.g. ``em>lm(top=8)``),
    and hands the ``k`` refined points on as its population. This is how several distinct
    solutions are found in one run.

    Parameters
    ----------
    stages : sequence of Algorithm
        The stages, run in order; each starts from what the previous one handed on.
    tops : sequence of int or None, optional
        ``top=k`` per stage (None: one start); give ``tops`` or ``options``, not both.
    options : sequence of StageOptions, optional
        Every chain option of each stage (``top``, ``budget``, ``memory``), as parsed from a spec.
    """

    def __init__(
        self,
        stages: Sequence[Algorithm],
        tops: Sequence[int | None] | None = None,
        options: Sequence[StageOptions] | None = None,
    ):
        stages = list(stages)
        if not stages:
            raise SpecError("a chain needs at least one stage")
        for s in stages:
            if not isinstance(s, Algorithm):
                raise TypeError(f"chain stages must be Algorithm instances, got {type(s).__name__}")
        if options is None:
            tops = list(tops) if tops is not None else [None] * len(stages)
            if len(tops) != len(stages):
                raise ValueError(f"tops has {len(tops)} entries for {len(stages)} stages")
            options = [StageOptions.parse(s.name, top=k) for s, k in zip(stages, tops, strict=True)]
        elif tops is not None:
            raise ValueError("give tops or options, not both")
        options = list(options)
        if len(options) != len(stages):
            raise ValueError(f"options has {len(options)} entries for {len(stages)} stages")
        for s, o in zip(stages, options, strict=True):
            if isinstance(s, CompositeStage) and o != StageOptions():
                raise SpecError(
                    f"{s.spec}: a composite stage takes no chain options (give a restart its budget in '*(budget=...)')"
                )
        self.stages = stages
        self.options = options

    @property
    def tops(self) -> list[int | None]:
        return [o.top for o in self.options]

    @property
    def spec(self) -> str:
        return ">".join(stage_spec(s, o) for s, o in zip(self.stages, self.options, strict=True))

    @property
    def stochastic(self) -> bool:
        return any(s.stochastic for s in self.stages)

    def __repr__(self) -> str:
        return f"<Chain {self.spec}>"

    def run(
        self,
        problem: Problem,
        *,
        x0: Any = None,
        seed: SeedLike = None,
        stopping: Stopping | None = None,
        callback: Callable[[IterationInfo], Any] | None = None,
        nonfinite: str = "stop",
        success_atol: float | None = None,
    ) -> Result:
        """Run every stage on ``problem`` and return the combined :class:`Result`."""
        stopping = stopping or Stopping()
        if not problem.has_finite_bounds:  # checked here once for every stage that needs it
            for stage in self.stages:
                if stage.needs_finite_bounds:
                    require_finite(problem.lower, problem.upper, stage.name)
        start = Start.of(x0, problem.lower, problem.upper, problem.name)
        rng = make_rng(seed)
        ev = Evaluator(
            problem,
            max_evals=stopping.max_evals,
            max_time=stopping.max_time,
            target=stopping.target,
            nonfinite=nonfinite,
            callback=callback,
        )
        run = RunContext(ev, stopping, success_atol)
        outcome, results, _, start = run_items(self, run, start, rng)
        last = results[-1]
        x, fun = best_point(ev, start)
        composite = any(isinstance(s, CompositeStage) for s in self.stages)
        return Result(
            x=x,
            fun=fun,
            nfev=ev.nfev,
            njev=ev.njev,
            nit=ev.nit,
            success=judge(problem, x, fun, last.stop_reason, success_atol, stopping.target),
            message=last.message,
            time=ev.elapsed,
            stop_reason=last.stop_reason,
            trace=ev.trace,
            stages=results if len(self.stages) > 1 or composite else [],
            method=self.spec,
            problem=problem.name,
            population=None if outcome is None else outcome.population,
            population_f=None if outcome is None else outcome.population_f,
        )


def run_items(
    chain: Chain, run: RunContext, start: Start, rng: np.random.Generator
) -> tuple[Outcome | None, list[Result], bool, Start]:
    """Run a chain's stages in order in ``run``; returns the last outcome, every stage result,
    whether a stop signal ended it, and the start the next stage would get.
    """
    results: list[Result] = []
    outcome: Outcome | None = None
    stopped = False
    for algorithm, options in zip(chain.stages, chain.options, strict=True):
        if isinstance(algorithm, CompositeStage):
            outcome, made, stopped = algorithm.run_in(run, start, rng)
            results.extend(made)
        else:
            outcome, stage_result, stopped = run_stage(algorithm, options, run, start, rng)
            results.append(stage_result)
        if stopped:
            break
        start = _handoff(outcome, run.evaluator, start)
    return outcome, results, stopped, start


def ends_enclosing(result: Result, ev: Evaluator, outer: float) -> bool:
    """Whether a stage result that ended by a stop signal ends the enclosing level too: every
    signal does, except a budget signal from a cap below ``outer`` (the enclosing budget).
    """
    if result.stop_reason == "budget":
        return ev.nfev >= outer
    return result.stop_reason in ("target", "time", "callback", "nonfinite")


@contextmanager
def capped_budget(ev: Evaluator, budget: int | None) -> Iterator[float]:
    """Lower the evaluator's budget to ``budget`` more evaluations for a while; yields the
    enclosing budget (restored on exit). The evaluator's exact cut then applies to the cap.
    """
    outer = ev.max_evals
    if budget is not None:
        ev.max_evals = min(outer, ev.nfev + budget)
    try:
        yield outer
    finally:
        ev.lift_cap(outer)


def run_stage(
    algorithm: Algorithm, options: StageOptions, run: RunContext, start: Start, rng: np.random.Generator
) -> tuple[Outcome | None, Result, bool]:
    """Run one stage; a StopRun signal ends it, and the chain unless it is the stage's own cap."""
    ev, stopping = run.evaluator, run.stopping
    ev.stage = algorithm.name + run.tag
    nfev0, njev0, nit0, trace0, t0 = ev.nfev, ev.njev, ev.nit, ev.trace_length, time.perf_counter()
    outcome: Outcome | None = None
    refined = Refined()
    memory = None if options.memory is None else run.memory(options.memory)
    with capped_budget(ev, options.budget) as outer:
        try:
            fresh = start if memory is None else new_starts(start, memory, ev, options.top or 1)
            if fresh is None:  # the stage is skipped; its result reports the start it was given
                outcome = Outcome(
                    "converged",
                    "skipped: every start lies within the critical distance of a basin already searched (basin memory)",
                )
            elif options.top is None:
                start = fresh
                if memory is not None:
                    ev.begin_scope()
                try:
                    outcome = algorithm.run(ev, start, rng, stopping)
                finally:
                    if memory is not None:
                        remember(memory, start, ev)
            else:
                start = fresh
                outcome = multistart(algorithm, options.top, ev, start, rng, stopping, refined, memory)
            reason, detail, stopped = outcome.stop_reason, outcome.message, False
            if ev.stop_signal is not None:  # the plugin swallowed a stop signal: the latched one is the truth
                reason, detail = ev.stop_signal.reason, str(ev.stop_signal)
                stopped = not (reason == "budget" and ev.nfev < outer)
        except StopRun as signal:  # budget, target, time, callback, non-finite value
            reason, detail = signal.reason, str(signal)
            stopped = not (reason == "budget" and ev.nfev < outer)  # the stage's own cap lets the chain go on
            if refined.points:
                outcome = refined.outcome(reason, detail)
    declared = type(algorithm).declared_reason(reason)  # the stage's own meaning; undeclared: fails naming it
    x, fun = best_point(ev, start)
    message = declared.doc + (f": {detail}" if detail and detail != reason else "")
    result = Result(
        x=x,
        fun=fun,
        nfev=ev.nfev - nfev0,
        njev=ev.njev - njev0,
        nit=ev.nit - nit0,
        success=judge(ev.problem, x, fun, reason, run.success_atol, stopping.target),
        message=message,
        time=time.perf_counter() - t0,
        stop_reason=reason,
        trace=ev.trace[trace0:],
        method=stage_spec(algorithm, options),
        problem=ev.problem.name,
        population=None if outcome is None else outcome.population,
        population_f=None if outcome is None else outcome.population_f,
    )
    return outcome, result, stopped


def _handoff(outcome: Outcome | None, ev: Evaluator, previous: Start) -> Start:
    if outcome is not None and outcome.population is not None:
        return Start(outcome.population, outcome.population_f)
    if ev.best_x is not None:
        return Start(ev.best_x[None, :], np.array([ev.best_f]))
    return previous


def best_point(ev: Evaluator, start: Start) -> tuple[np.ndarray, float]:
    """The run's best point and value so far; before any evaluation, the start's best (value inf)."""
    if ev.best_x is not None:
        return ev.best_x.copy(), ev.best_f
    point = start.best()
    return (np.full(ev.n, np.nan) if point is None else point), float("inf")


def judge(
    problem: Problem, x: np.ndarray, fun: float, reason: str, atol: float | None, target: float | None = None
) -> bool | None:
    """The framework's judge: the problem's own test when it has one, else ``fun <= target`` when
    a target is given, else None (no known optimum: no claim of success; see ``stop_reason``).
    """
    if not np.all(np.isfinite(x)):
        return False
    verdict = problem.judge(x, fun) if atol is None else problem.judge(x, fun, atol)
    if verdict is None and target is not None:
        return bool(fun <= target)
    return None if verdict is None else bool(verdict)
