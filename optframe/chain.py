"""Hybrid chains and the run driver.

A chain is data: a list of configured algorithms run in order on one evaluator (so they share
one budget and one set of counters); each stage starts from the previous stage's population
when it hands one over, and otherwise from the best point so far. ``em>mdfp`` is such a chain,
and a single algorithm is a chain of one stage.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .algorithm import Algorithm, Outcome, Start
from .bounds import require_finite
from .errors import RegistryError, SpecError, StopRun
from .evaluator import Evaluator, IterationInfo
from .problem import Problem
from .registry import Alias, algorithms
from .result import CONVERGED, STOP_REASONS, Result, Stopping
from .seeding import SeedLike, make_rng
from .spec import StageSpec, parse_chain

_MAX_ALIAS_DEPTH = 8


class Chain:
    """Stages run in order on one shared evaluator. Build one from a spec with :meth:`from_spec`.

    ``tops[i] = k`` makes stage ``i`` a multi-start stage: it runs once from each of the ``k``
    best points handed over by the previous stage (spec option ``top=k``, e.g. ``em>lm(top=8)``),
    and hands the ``k`` refined points on as its population. This is how several distinct
    solutions are found in one run.
    """

    def __init__(self, stages: Sequence[Algorithm], tops: Sequence[int | None] | None = None):
        stages = list(stages)
        if not stages:
            raise SpecError("a chain needs at least one stage")
        for s in stages:
            if not isinstance(s, Algorithm):
                raise TypeError(f"chain stages must be Algorithm instances, got {type(s).__name__}")
        tops = list(tops) if tops is not None else [None] * len(stages)
        if len(tops) != len(stages):
            raise ValueError(f"tops has {len(tops)} entries for {len(stages)} stages")
        for s, k in zip(stages, tops):
            if k is not None and (isinstance(k, bool) or not isinstance(k, int) or k < 1):
                raise SpecError(f"{s.name}: top must be a positive integer, got {k!r}")
        self.stages = stages
        self.tops = tops

    @classmethod
    def from_spec(cls, spec: str) -> Chain:
        """``"em(m=10)>mdfp(step=0.5)"`` -> a chain of configured algorithms (aliases expanded)."""
        built = _build_stages(parse_chain(spec), depth=0)
        return cls([a for a, _ in built], [k for _, k in built])

    @property
    def spec(self) -> str:
        return ">".join(_stage_spec(s, k) for s, k in zip(self.stages, self.tops))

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
        results: list[Result] = []
        outcome: Outcome | None = None
        for algorithm, top in zip(self.stages, self.tops):
            outcome, stage_result, stopped = _run_stage(algorithm, top, ev, start, rng, stopping, success_atol)
            results.append(stage_result)
            if stopped:
                break
            start = _handoff(outcome, ev, start)
        last = results[-1]
        x, fun = _best(ev, start)
        return Result(
            x=x, fun=fun, nfev=ev.nfev, njev=ev.njev, nit=ev.nit,
            success=_judge(problem, x, fun, last.stop_reason, success_atol, stopping.target),
            message=last.message, time=ev.elapsed, stop_reason=last.stop_reason, trace=ev.trace,
            stages=results if len(self.stages) > 1 else [], method=self.spec, problem=problem.name,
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


def _stage_spec(algorithm: Algorithm, top: int | None) -> str:
    if top is None:
        return algorithm.spec
    inner = algorithm.spec
    if inner.endswith(")"):
        return f"{inner[:-1]}, top={top})"
    return f"{inner}(top={top})"


def _build_stages(specs: list[StageSpec], depth: int) -> list[tuple[Algorithm, int | None]]:
    if depth > _MAX_ALIAS_DEPTH:
        raise RegistryError("aliases nest too deeply (a cycle?)")
    stages: list[tuple[Algorithm, int | None]] = []
    for stage in specs:
        obj = algorithms.get(stage.name)
        kwargs = dict(stage.kwargs)
        top = kwargs.pop("top", None)  # reserved: a chain option, not an algorithm parameter
        if isinstance(obj, Alias):
            if kwargs or top is not None:
                raise SpecError(f"{stage.name!r} is an alias for {obj.spec!r}; set parameters on its stages instead")
            stages.extend(_build_stages(parse_chain(obj.spec), depth + 1))
        elif isinstance(obj, type) and issubclass(obj, Algorithm):
            stages.append((obj.from_registry(stage.name, **kwargs), top))  # named as registered
        else:
            raise RegistryError(f"algorithm plugin {stage.name!r} is {obj!r}, not an Algorithm subclass or Alias")
    return stages


def _run_stage(algorithm: Algorithm, top: int | None, ev: Evaluator, start: Start, rng: np.random.Generator,
               stopping: Stopping, success_atol: float | None) -> tuple[Outcome | None, Result, bool]:
    """Run one stage; a StopRun signal ends it (and the chain) with the signal's reason."""
    ev.stage = algorithm.name
    nfev0, njev0, nit0, trace0, t0 = ev.nfev, ev.njev, ev.nit, ev.trace_length, time.perf_counter()
    outcome: Outcome | None = None
    refined = _Refined()
    try:
        if top is None:
            outcome = algorithm.run(ev, start, rng, stopping)
        else:
            outcome = _multistart(algorithm, top, ev, start, rng, stopping, refined)
        reason, detail, stopped = outcome.stop_reason, outcome.message, False
        if ev.stop_signal is not None:  # the plugin swallowed a stop signal: the latched one is the truth
            reason, detail, stopped = ev.stop_signal.reason, str(ev.stop_signal), True
    except StopRun as signal:  # budget, target, time, callback, non-finite value
        reason, detail, stopped = signal.reason, str(signal), True
        if refined.points:
            outcome = refined.outcome(reason, detail)
    if reason not in STOP_REASONS:
        raise RegistryError(f"algorithm {algorithm.name!r} returned unknown stop reason {reason!r}")
    x, fun = _best(ev, start)
    message = STOP_REASONS[reason] + (f": {detail}" if detail and detail != reason else "")
    result = Result(
        x=x, fun=fun, nfev=ev.nfev - nfev0, njev=ev.njev - njev0, nit=ev.nit - nit0,
        success=_judge(ev.problem, x, fun, reason, success_atol, stopping.target), message=message,
        time=time.perf_counter() - t0, stop_reason=reason, trace=ev.trace[trace0:], method=algorithm.spec,
        problem=ev.problem.name,
        population=None if outcome is None else outcome.population,
        population_f=None if outcome is None else outcome.population_f,
    )
    return outcome, result, stopped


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
                stopping: Stopping, refined: _Refined) -> Outcome:
    """Run ``algorithm`` from each of the ``top`` best start points; hand over each one's best."""
    ranked = start.ranked()
    points = [None] if ranked.empty else list(ranked.points[:top])
    values = [None] * len(points) if ranked.values is None else list(ranked.values[:top])
    for x, f in zip(points, values):
        ev.begin_scope()
        single = Start() if x is None else Start(x[None, :], None if f is None else np.array([f]))
        sub = algorithm.run(ev, single, rng, stopping)
        refined.reasons.append(sub.stop_reason)
        keep_start = ev.scope_x is None or (f is not None and f <= ev.scope_f)
        if keep_start and x is None:
            continue  # nothing was evaluated from an empty start: there is no point to hand over
        refined.points.append(x if keep_start else ev.scope_x)
        refined.values.append((np.inf if f is None else f) if keep_start else ev.scope_f)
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
    a target is given, else None (no known optimum: no claim of success; see ``stop_reason``)."""
    if not np.all(np.isfinite(x)):
        return False
    verdict = problem.judge(x, fun) if atol is None else problem.judge(x, fun, atol)
    if verdict is None and target is not None:
        return bool(fun <= target)
    return None if verdict is None else bool(verdict)
