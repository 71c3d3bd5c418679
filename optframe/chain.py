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

This module holds the chain itself (built from a spec, rendered back to one, run on a problem);
running its stages is :mod:`optframe.stages`, and the starts of ``top``/``memory`` stages are
:mod:`optframe.multistart`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from .algorithm import Algorithm, Start
from .bounds import require_finite
from .errors import RegistryError, SpecError
from .evaluator import Evaluator
from .problem import Problem
from .registry import Alias, algorithms
from .result import IterationInfo, Result, Stopping
from .seeding import SeedLike, make_rng
from .spec import ItemSpec, RepeatSpec, parse_chain
from .stages import CHAIN_OPTIONS, CompositeStage, RunContext, StageOptions, best_point, judge, run_items, stage_spec

# The names plugins import from here (the stage machinery lives in optframe.stages).
__all__ = ["CHAIN_OPTIONS", "Chain", "CompositeStage", "RunContext", "StageOptions", "as_chain", "run_items"]

_MAX_ALIAS_DEPTH = 8


class Chain:
    """Stages run in order on one shared evaluator. Build one from a spec with :meth:`from_spec`.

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

    @classmethod
    def from_spec(cls, spec: str) -> Chain:
        """``"em(m=10)>mdfp(step=0.5)"`` -> a chain of configured algorithms (aliases expanded)."""
        built = _build_stages(parse_chain(spec), depth=0)
        return cls([a for a, _ in built], options=[o for _, o in built])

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


def as_chain(method: str | Algorithm | Chain) -> Chain:
    """A :class:`Chain` from what a user may pass as a method.

    Parameters
    ----------
    method : str, Algorithm or Chain
        A spec string (``"em>bfgs"``), one algorithm (a one-stage chain) or a chain (returned as it is).

    Returns
    -------
    Chain

    Raises
    ------
    TypeError
        For anything else; a bad spec string raises the spec's own error.
    """
    if isinstance(method, Chain):
        return method
    if isinstance(method, Algorithm):
        return Chain([method])
    if isinstance(method, str):
        return Chain.from_spec(method)
    raise TypeError(f"method must be a spec string, an Algorithm or a Chain, got {type(method).__name__}")


def _build_stages(specs: list[ItemSpec], depth: int) -> list[tuple[Algorithm, StageOptions]]:
    if depth > _MAX_ALIAS_DEPTH:
        raise RegistryError("aliases nest too deeply (a cycle?)")
    stages: list[tuple[Algorithm, StageOptions]] = []
    for stage in specs:
        if isinstance(stage, RepeatSpec):
            from .restart import Restart

            body = _build_stages(stage.body, depth)
            stages.append(
                (Restart(Chain([a for a, _ in body], options=[o for _, o in body]), **stage.options), StageOptions())
            )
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
            stages.append(
                (
                    obj.from_registry(stage.name, **kwargs),  # named as registered
                    StageOptions.parse(stage.name, **chain_kwargs),
                )
            )
        else:
            raise RegistryError(f"algorithm plugin {stage.name!r} is {obj!r}, not an Algorithm subclass or Alias")
    return stages
