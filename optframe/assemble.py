"""From what a user passes to what runs: spec strings to stage trees, and to problems.

:func:`build_chain` turns a spec (``"em(m=10)>mdfp(step=0.5)"``, ``"(em>bfgs)*"``) into a
:class:`~optframe.stages.Chain` of configured algorithms: each name is looked up in the
registry (aliases expanded, at most eight deep), its chain options (``top``, ``budget``,
``memory``) are split from its parameters, and a repeat becomes a
:class:`~optframe.restart.Restart` around the chain of its body. :func:`as_chain` and
:func:`as_problem` accept what :func:`optframe.minimize` accepts as a method and as a problem.

This module sits above the registry and the chain machinery, so neither needs to import the
other: the chain never builds restarts, and the contracts never look a name up.
"""

from __future__ import annotations

from typing import Any

from .algorithm import Algorithm
from .errors import RegistryError, SpecError
from .problem import FunctionProblem, Problem
from .registry import Alias, algorithms, make_problem
from .restart import Restart
from .spec import ItemSpec, RepeatSpec, parse_chain
from .stages import CHAIN_OPTIONS, Chain, StageOptions

_MAX_ALIAS_DEPTH = 8


def build_chain(spec: str) -> Chain:
    """``"em(m=10)>mdfp(step=0.5)"`` -> a chain of configured algorithms (aliases expanded).

    Parameters
    ----------
    spec : str
        A spec string: stages joined by ``>``, each ``name`` or ``name(key=value, ...)``, groups
        and repeats (``(em>bfgs)*``).

    Returns
    -------
    Chain
        The chain; every stage is named by the name it was looked up by.
    """
    return _chain_of(_build_stages(parse_chain(spec), depth=0))


def as_chain(method: str | Algorithm | Chain) -> Chain:
    """A :class:`~optframe.stages.Chain` from what a user may pass as a method.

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
        return build_chain(method)
    raise TypeError(f"method must be a spec string, an Algorithm or a Chain, got {type(method).__name__}")


def _chain_of(built: list[tuple[Algorithm, StageOptions]]) -> Chain:
    return Chain([algorithm for algorithm, _ in built], options=[options for _, options in built])


def _build_stages(specs: list[ItemSpec], depth: int) -> list[tuple[Algorithm, StageOptions]]:
    if depth > _MAX_ALIAS_DEPTH:
        raise RegistryError("aliases nest too deeply (a cycle?)")
    stages: list[tuple[Algorithm, StageOptions]] = []
    for stage in specs:
        if isinstance(stage, RepeatSpec):
            stages.append((Restart(_chain_of(_build_stages(stage.body, depth)), **stage.options), StageOptions()))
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


def as_problem(fun: Any, bounds: Any = None, *, jac: Any = None, vectorized: bool = False) -> Problem:
    """A :class:`~optframe.problem.Problem` from a problem, a registry spec string, or a callable with bounds.

    Parameters
    ----------
    fun : Problem, str or callable
        A problem (returned as it is), a registry spec such as ``"hedar:booth"``, or a callable.
    bounds : sequence of (min, max) pairs or ``scipy.optimize.Bounds``, optional
        Required for a callable; refused with a problem.
    jac : callable or bool, optional
        The gradient of a callable (see :class:`~optframe.problem.FunctionProblem`).
    vectorized : bool
        Whether a callable takes a batch ``(k, n)``.

    Returns
    -------
    Problem
        The problem.
    """
    if isinstance(fun, Problem):
        if bounds is not None or jac is not None:
            raise TypeError(f"bounds and jac come from the problem {fun.name!r}; do not pass them too")
        return fun
    if isinstance(fun, str):
        return make_problem(fun)
    return FunctionProblem(fun, bounds, jac=jac, vectorized=vectorized)
