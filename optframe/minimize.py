"""``optframe.minimize``: the one obvious entry point, in the spirit of ``scipy.optimize.minimize``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .algorithm import Algorithm
from .chain import Chain, as_chain
from .errors import ParameterError
from .evaluator import IterationInfo
from .problem import Problem, as_problem
from .result import Result, Stopping
from .seeding import SeedLike

#: The method used when none is given: ``auto``, a portfolio planned from the problem's
#: properties (optframe.algorithms.auto: a probe, then restarts of a global stage each followed
#: by a local search away from known basins) that spends the whole budget unless a target is met.
#: The paper's EM-MDFP stays available as "em-mdfp".
DEFAULT_METHOD = "auto"
#: The evaluation budget used when none is given.
DEFAULT_MAX_EVALS = 10_000

_STOPPING_OPTIONS = ("max_iter", "gtol", "target", "max_time")
_RUN_OPTIONS = ("nonfinite", "success_atol", "vectorized")


def minimize(
    fun: Callable[..., Any] | Problem | str,
    bounds: Any = None,
    method: str | Algorithm | Chain = DEFAULT_METHOD,
    x0: Any = None,
    jac: Callable[..., Any] | bool | None = None,
    seed: SeedLike = None,
    max_evals: int | None = DEFAULT_MAX_EVALS,
    callback: Callable[[IterationInfo], Any] | None = None,
    **options: Any,
) -> Result:
    """Minimise ``fun`` over a box.

    Parameters
    ----------
    fun : callable, Problem or str
        A callable ``fun(x) -> float`` (with ``bounds``), a :class:`Problem`, or a registry name
        such as ``"hedar:michalewicz(n=5)"``.
    bounds : sequence of (min, max) pairs or ``scipy.optimize.Bounds``
        Required for a callable; comes from the problem otherwise.
    method : str, Algorithm or Chain
        A spec string such as ``"em(m=10)>mdfp(step=0.5)"`` or a registered name.
    x0 : array_like, optional
        A start point ``(n,)`` or population ``(m, n)``, inside the bounds.
    jac : callable or True, optional
        Gradient of a callable ``fun`` (True: ``fun`` returns ``(f, g)``).
    seed : int, SeedSequence or Generator, optional
        The run's random stream (``None``: fresh entropy).
    max_evals : int or None
        Evaluation budget (None: no budget; then an iteration cap or time limit should be set).
    callback : callable, optional
        ``callback(IterationInfo)`` after each iteration; return True to stop.
    **options
        Stopping rules ``max_iter``, ``gtol``, ``target``, ``max_time``; run options
        ``nonfinite`` ("stop" or "inf"), ``success_atol``, ``vectorized`` (for a callable);
        any other keyword is a parameter of ``method`` when it is a single algorithm.
    """
    vectorized = bool(options.pop("vectorized", False))
    problem = as_problem(fun, bounds, jac=jac, vectorized=vectorized)
    stopping = Stopping(max_evals=max_evals, **{k: options.pop(k) for k in _STOPPING_OPTIONS if k in options})
    run_options = {k: options.pop(k) for k in _RUN_OPTIONS if k in options}
    chain = _with_parameters(as_chain(method), options)
    return chain.run(problem, x0=x0, seed=seed, stopping=stopping, callback=callback, **run_options)


def _with_parameters(chain: Chain, params: dict[str, Any]) -> Chain:
    """Apply leftover keyword options as the parameters of a one-stage method."""
    if not params:
        return chain
    if len(chain.stages) != 1:
        raise ParameterError(
            f"options {sorted(params)} are ambiguous for the chain {chain.spec!r}: set them in the spec, "
            "e.g. 'em(m=20)>mdfp(step=0.5)'"
        )
    stage = chain.stages[0]
    merged = {**_explicit(stage), **params}
    return Chain([type(stage)(**merged)])


def _explicit(stage: Algorithm) -> dict[str, Any]:
    import dataclasses

    return {f.name: getattr(stage.params, f.name) for f in dataclasses.fields(stage.params)}
