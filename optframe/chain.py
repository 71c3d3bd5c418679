"""Hybrid chains and the run driver.

A chain is data: a list of configured algorithms run in order on one evaluator (so they share
one budget and one set of counters); each stage starts from the previous stage's population
when it hands one over, and otherwise from the best point so far. ``em>mdfp`` is such a chain,
and a single algorithm is a chain of one stage.

Chain options, set in a stage's parentheses but read by the chain (not the algorithm):

* ``top=k``: a multi-start stage, run from each of the ``k`` best points handed over;
* ``budget=N``: the stage may spend at most ``N`` evaluations (exactly: the evaluator cuts a
  batch at the cap); when they are spent the chain goes on with the next stage;
* ``memory=True`` (or a number, MLSL's sigma): the stage does not start within the critical
  distance of a start or end point of an earlier ``memory`` stage of the run
  (:mod:`optframe.basins`); a stage left with no start is skipped.

A stage may also be a composite (:class:`CompositeStage`, e.g. a repeated group ``(em>bfgs)*``,
:mod:`optframe.restart`), which runs stages of its own on the same evaluator; every stage run it
makes is one entry of ``Result.stages``.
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
from .errors import BudgetExhausted, CallbackStop, RegistryError, SpecError, StopRun, TargetReached, TimeLimitReached
from .evaluator import Evaluator, IterationInfo
from .problem import Problem
from .registry import Alias, algorithms
from .result import CONVERGED, STOP_REASONS, Result, Stopping
from .seeding import SeedLike, make_rng
from .spec import ItemSpec, RepeatSpec, parse_chain

_MAX_ALIAS_DEPTH = 8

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
        elif memory is not None and (isinstance(memory, bool) or not isinstance(memory, (int, float))
                                     or not memory > 0):
            raise SpecError(f"{who}: memory must be True, False or a positive sigma, got {memory!r}")
        return cls(None if top is None else int(top), None if budget is None else int(budget),
                   None if memory is None else float(memory))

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
    def run_in(self, run: RunContext, start: Start,
               rng: np.random.Generator) -> tuple[Outcome | None, list[Result], bool]:
        """Run on ``run.evaluator`` from ``start``; return (outcome, stage results, stopped)."""


class Chain:
    """Stages run in order on one shared evaluator. Build one from a spec with :meth:`from_spec`.

    ``tops[i] = k`` makes stage ``i`` a multi-start stage: it runs once from each of the ``k``
    best points handed over by the previous stage (spec option ``top=k``, e.g. ``em>lm(top=8)``),
    and hands the ``k`` refined points on as its population. This is how several distinct
    solutions are found in one run.
    """

    def __init__(self, stages: Sequence[Algorithm], tops: Sequence[int | None] | None = None,
                 options: Sequence[StageOptions] | None = None):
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
                raise SpecError(f"{s.spec}: a composite stage takes no chain options (give a restart its budget "
                                "in '*(budget=...)')")
        self.stages = stages
        self.options = options

    @property
    def tops(self) -> list[int | None]:
        return [o.top for o in self.options]

    @classmethod
    def from_spec(cls, spec: str) -> Chain:
        """``"em(m=10)>mdfp(step=0.5)"`` -> a chain of configured algorithms (aliases expanded)."""
        built = _build_stages(parse_chain(spec), depth=0)
        return cls([a for a, _ in built], options=[o for _, o in built])

    @property
    def spec(self) -> str:
        return ">".join(_stage_spec(s, o) for s, o in zip(self.stages, self.options, strict=True))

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
        ev = Evaluator(problem, max_evals=stopping.max_evals, max_time=stopping.max_time,
                       target=stopping.target, nonfinite=nonfinite, callback=callback)
        run = RunContext(ev, stopping, success_atol)
        outcome, results, _, start = run_items(self, run, start, rng)
        last = results[-1]
        x, fun = _best(ev, start)
        composite = any(isinstance(s, CompositeStage) for s in self.stages)
        return Result(
            x=x, fun=fun, nfev=ev.nfev, njev=ev.njev, nit=ev.nit,
            success=_judge(problem, x, fun, last.stop_reason, success_atol, stopping.target),
            message=last.message, time=ev.elapsed, stop_reason=last.stop_reason, trace=ev.trace,
            stages=results if len(self.stages) > 1 or composite else [], method=self.spec, problem=problem.name,
            population=None if outcome is None else outcome.population,
            population_f=None if outcome is None else outcome.population_f,
        )


def as_chain(method: str | Algorithm | Chain) -> Chain:
    if isinstance(method, Chain):
        return method
    if isinstance(method, Algorithm):
        return Chain([method])
    if isinstance(method, str):
        return Chain.from_spec(method)
    raise TypeError(f"method must be a spec string, an Algorithm or a Chain, got {type(method).__name__}")


def _stage_spec(algorithm: Algorithm, options: StageOptions) -> str:
    extra = options.render()
    inner = algorithm.spec
    if not extra:
        return inner
    if inner.endswith(")"):
        return f"{inner[:-1]}, {', '.join(extra)})"
    return f"{inner}({', '.join(extra)})"


def _build_stages(specs: list[ItemSpec], depth: int) -> list[tuple[Algorithm, StageOptions]]:
    if depth > _MAX_ALIAS_DEPTH:
        raise RegistryError("aliases nest too deeply (a cycle?)")
    stages: list[tuple[Algorithm, StageOptions]] = []
    for stage in specs:
        if isinstance(stage, RepeatSpec):
            from .restart import Restart

            body = _build_stages(stage.body, depth)
            stages.append((Restart(Chain([a for a, _ in body], options=[o for _, o in body]), **stage.options),
                           StageOptions()))
            continue
        obj = algorithms.get(stage.name)
        kwargs = dict(stage.kwargs)
        # reserved: chain options, not algorithm parameters
        chain_kwargs = {k: kwargs.pop(k) for k in CHAIN_OPTIONS if k in kwargs}
        if isinstance(obj, Alias):
            if kwargs or chain_kwargs:
                raise SpecError(f"{stage.name!r} is an alias for {obj.spec!r}; set parameters on its stages instead")
            stages.extend(_build_stages(parse_chain(obj.spec), depth + 1))
        elif isinstance(obj, type) and issubclass(obj, Algorithm):
            stages.append((obj.from_registry(stage.name, **kwargs),  # named as registered
                           StageOptions.parse(stage.name, **chain_kwargs)))
        else:
            raise RegistryError(f"algorithm plugin {stage.name!r} is {obj!r}, not an Algorithm subclass or Alias")
    return stages


def run_items(chain: Chain, run: RunContext, start: Start,
              rng: np.random.Generator) -> tuple[Outcome | None, list[Result], bool, Start]:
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
            outcome, stage_result, stopped = _run_stage(algorithm, options, run, start, rng)
            results.append(stage_result)
        if stopped:
            break
        start = _handoff(outcome, run.evaluator, start)
    return outcome, results, stopped, start


def _signalled(result: Result, ev: Evaluator, outer: float) -> bool:
    """Whether a stage result that ended by a stop signal ends the enclosing level too: every
    signal does, except a budget signal from a cap below ``outer`` (the enclosing budget).
    """
    if result.stop_reason == "budget":
        return ev.nfev >= outer
    return result.stop_reason in ("target", "time", "callback", "nonfinite")


@contextmanager
def _capped(ev: Evaluator, budget: int | None) -> Iterator[float]:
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


def _run_stage(algorithm: Algorithm, options: StageOptions, run: RunContext, start: Start,
               rng: np.random.Generator) -> tuple[Outcome | None, Result, bool]:
    """Run one stage; a StopRun signal ends it, and the chain unless it is the stage's own cap."""
    ev, stopping = run.evaluator, run.stopping
    ev.stage = algorithm.name + run.tag
    nfev0, njev0, nit0, trace0, t0 = ev.nfev, ev.njev, ev.nit, ev.trace_length, time.perf_counter()
    outcome: Outcome | None = None
    refined = _Refined()
    memory = None if options.memory is None else run.memory(options.memory)
    with _capped(ev, options.budget) as outer:
        try:
            fresh = start if memory is None else _new_starts(start, memory, ev, options.top or 1)
            if fresh is None:  # the stage is skipped; its result reports the start it was given
                outcome = Outcome("converged", "skipped: every start lies within the critical distance of a "
                                               "basin already searched (basin memory)")
            elif options.top is None:
                start = fresh
                if memory is not None:
                    ev.begin_scope()
                try:
                    outcome = algorithm.run(ev, start, rng, stopping)
                finally:
                    if memory is not None:
                        _remember(memory, start, ev)
            else:
                start = fresh
                outcome = _multistart(algorithm, options.top, ev, start, rng, stopping, refined, memory)
            reason, detail, stopped = outcome.stop_reason, outcome.message, False
            if ev.stop_signal is not None:  # the plugin swallowed a stop signal: the latched one is the truth
                reason, detail = ev.stop_signal.reason, str(ev.stop_signal)
                stopped = not (reason == "budget" and ev.nfev < outer)
        except StopRun as signal:  # budget, target, time, callback, non-finite value
            reason, detail = signal.reason, str(signal)
            stopped = not (reason == "budget" and ev.nfev < outer)  # the stage's own cap lets the chain go on
            if refined.points:
                outcome = refined.outcome(reason, detail)
    if reason not in STOP_REASONS:
        raise RegistryError(f"algorithm {algorithm.name!r} returned unknown stop reason {reason!r}")
    x, fun = _best(ev, start)
    message = STOP_REASONS[reason] + (f": {detail}" if detail and detail != reason else "")
    result = Result(
        x=x, fun=fun, nfev=ev.nfev - nfev0, njev=ev.njev - njev0, nit=ev.nit - nit0,
        success=_judge(ev.problem, x, fun, reason, run.success_atol, stopping.target), message=message,
        time=time.perf_counter() - t0, stop_reason=reason, trace=ev.trace[trace0:],
        method=_stage_spec(algorithm, options), problem=ev.problem.name,
        population=None if outcome is None else outcome.population,
        population_f=None if outcome is None else outcome.population_f,
    )
    return outcome, result, stopped


def _remember(memory: BasinMemory, start: Start, ev: Evaluator) -> None:
    """Record a local search's start (with its value when known) and its end (the scope's best)."""
    ranked = start.ranked()
    if ranked.points is not None and len(ranked.points) > 0:
        memory.add(ranked.points[0], None if ranked.values is None else float(ranked.values[0]))
    if ev.scope_x is not None:
        memory.add(ev.scope_x, ev.scope_f)


def _new_starts(start: Start, memory: BasinMemory, ev: Evaluator, k: int) -> Start | None:
    """The (up to ``k``) best start points farther than the critical distance from every
    remembered basin point; ``None`` when there is none. An empty start stays empty.
    """
    ranked = start.ranked()
    points = ranked.points
    if points is None or len(points) == 0:
        return start
    values = [None] * len(points) if ranked.values is None else ranked.values.tolist()
    keep = [i for i, (x, f) in enumerate(zip(points, values, strict=True)) if memory.is_new(x, ev.nfev, f)][:k]
    if not keep:
        return None
    return Start(points[keep], None if ranked.values is None else ranked.values[keep])


class _Refined:
    """The points refined so far by a multi-start stage (kept if a stop signal cuts it short)."""

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []
        self.values: list[float] = []
        self.reasons: list[str] = []

    def outcome(self, reason: str, detail: str = "") -> Outcome:
        counts = {r: self.reasons.count(r) for r in dict.fromkeys(self.reasons)}
        summary = ", ".join(f"{c} {r}" for r, c in counts.items())
        message = f"{len(self.reasons)} starts ({summary})" + (f"; {detail}" if detail else "")
        if not self.points:
            return Outcome(reason, message)
        return Outcome(reason, message, np.array(self.points), np.array(self.values))


def _multistart(algorithm: Algorithm, top: int, ev: Evaluator, start: Start, rng: np.random.Generator,
                stopping: Stopping, refined: _Refined, memory: BasinMemory | None = None) -> Outcome:
    """Run ``algorithm`` from each of the ``top`` best start points; hand over each one's best."""
    ranked = start.ranked()
    points: list[np.ndarray | None] = [None] if ranked.points is None or len(ranked.points) == 0 \
        else list(ranked.points[:top])
    values = [None] * len(points) if ranked.values is None else list(ranked.values[:top])
    # not strict: an empty start with (empty) values gives one None point and no value, as before
    for x, f in zip(points, values, strict=False):
        ev.begin_scope()
        single = Start() if x is None else Start(x[None, :], None if f is None else np.array([f]))
        if memory is not None and x is not None and refined.reasons and not memory.is_new(x, ev.nfev, f):
            continue  # an earlier start of this stage ended near it, as good or better
        try:
            sub = algorithm.run(ev, single, rng, stopping)
        finally:
            if memory is not None:
                _remember(memory, single, ev)
        refined.reasons.append(sub.stop_reason)
        scope_x = ev.scope_x
        if scope_x is not None and not (f is not None and f <= ev.scope_f):  # the run improved on its start
            refined.points.append(scope_x)
            refined.values.append(ev.scope_f)
        elif x is not None:  # the start is kept (from an empty start nothing was evaluated: nothing to hand over)
            refined.points.append(x)
            refined.values.append(np.inf if f is None else f)
    ev.begin_scope()
    last = refined.reasons[-1]
    return refined.outcome("converged" if all(r in CONVERGED for r in refined.reasons) else last)


def _handoff(outcome: Outcome | None, ev: Evaluator, previous: Start) -> Start:
    if outcome is not None and outcome.population is not None:
        return Start(outcome.population, outcome.population_f)
    if ev.best_x is not None:
        return Start(ev.best_x[None, :], np.array([ev.best_f]))
    return previous


def _best(ev: Evaluator, start: Start) -> tuple[np.ndarray, float]:
    if ev.best_x is not None:
        return ev.best_x.copy(), ev.best_f
    point = start.best()
    return (np.full(ev.n, np.nan) if point is None else point), float("inf")


def _judge(problem: Problem, x: np.ndarray, fun: float, reason: str, atol: float | None,
           target: float | None = None) -> bool | None:
    """The framework's judge: the problem's own test when it has one, else ``fun <= target`` when
    a target is given, else None (no known optimum: no claim of success; see ``stop_reason``).
    """
    if not np.all(np.isfinite(x)):
        return False
    verdict = problem.judge(x, fun) if atol is None else problem.judge(x, fun, atol)
    if verdict is None and target is not None:
        return bool(fun <= target)
    return None if verdict is None else bool(verdict)
