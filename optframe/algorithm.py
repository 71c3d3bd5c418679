"""The algorithm contract: a parameters dataclass and one ``run`` method on an evaluator,
plus the services every plugin shares (:func:`start_point`, :func:`require_stop_rule`).
"""

from __future__ import annotations

import abc
import dataclasses
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, get_args

import numpy as np
from typing_extensions import TypeVar

from .bounds import project, require_finite
from .errors import OutOfBoundsError, ParameterError, ShapeError, format_point
from .evaluator import Evaluator
from .params import Params
from .result import Stopping, StopReason, class_stop_reasons, stop_reason


@dataclass
class Start:
    """Where a stage starts: nothing, one point, or a population (``points`` is ``(m, n)``).

    ``values`` holds the objective values of ``points`` when they are already known (a previous
    stage evaluated them), so a stage need not spend evaluations on them again.

    Attributes
    ----------
    points : numpy.ndarray, optional
        The start points ``(m, n)`` (None: start from nothing).
    values : numpy.ndarray, optional
        Their objective values ``(m,)``, when known.
    """

    points: np.ndarray | None = None
    values: np.ndarray | None = None

    @classmethod
    def of(cls, x0: Any, lower: np.ndarray, upper: np.ndarray, name: str = "problem") -> Start:
        """Validate a user's start: None, a point ``(n,)`` or a population ``(m, n)`` inside the bounds."""
        if x0 is None:
            return cls()
        if isinstance(x0, Start):
            return x0
        n = lower.size
        try:
            X = np.array(x0, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"{name}: x0 must be numbers, got {x0!r}") from exc
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != n or X.shape[0] == 0:
            raise ShapeError(f"{name}: x0 has shape {np.shape(x0)}, expected ({n},) or (m, {n})")
        bad = ~((X >= lower) & (X <= upper))
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise OutOfBoundsError(
                f"{name}: x0 {format_point(X[row])} is outside the bounds: variable {col} = {float(X[row, col])!r} "
                f"not in [{float(lower[col])!r}, {float(upper[col])!r}]"
            )
        return cls(points=X)

    @property
    def empty(self) -> bool:
        """Whether there is no start point."""
        return self.points is None or len(self.points) == 0

    def best(self) -> np.ndarray | None:
        """The best known start point (the first one when values are unknown)."""
        points = self.points
        if points is None or len(points) == 0:
            return None
        if self.values is None:
            return np.array(points[0])
        return np.array(points[int(np.argmin(self.values))])

    def ranked(self) -> Start:
        """The same points, best first (order kept when values are unknown)."""
        if self.points is None or len(self.points) == 0 or self.values is None:
            return self
        order = np.argsort(self.values, kind="stable")
        return Start(self.points[order], self.values[order])

    def population(self, m: int, rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """``m`` points: the start points (best first, at most ``m``) topped up uniformly in the box."""
        ranked = self.ranked().points
        known = np.empty((0, lower.size)) if ranked is None else ranked[:m]
        fill = lower + rng.random((m - len(known), lower.size)) * (upper - lower)
        return fill if len(known) == 0 else np.concatenate([known, fill])


@dataclass
class Outcome:
    """What a stage's ``run`` returns when it ends by its own rule (not by a StopRun signal).

    ``stop_reason`` must be an identifier declared for the stage that returns it (a built-in of
    :data:`optframe.result.STOP_REASONS` or one of its class's ``stop_reasons``). An outcome does
    not know its stage, so it checks the spelling only; the chain checks the declaration where it
    knows the stage's class (:meth:`Algorithm.declared_reason`), and an undeclared reason fails
    there, naming the class and listing its valid reasons.

    Attributes
    ----------
    stop_reason : str
        Why the stage ended (a declared stop reason).
    message : str
        A human-readable account of the end, e.g. the final gradient norm.
    population : numpy.ndarray, optional
        The stage's final population ``(m, n)``, handed to the next stage of a chain.
    population_f : numpy.ndarray, optional
        The population's objective values ``(m,)``, when known.
    """

    stop_reason: str
    message: str = ""
    population: np.ndarray | None = None
    population_f: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.stop_reason, str) or not self.stop_reason.isidentifier():
            raise ParameterError(f"a stop reason must be an identifier, got {self.stop_reason!r}")


#: The parameters dataclass of an algorithm (``Algorithm[P]``; a bare ``Algorithm`` is ``Algorithm[Params]``).
P = TypeVar("P", bound=Params, covariant=True, default=Params)


class _AlgorithmMeta(abc.ABCMeta):
    @property
    def Params(cls) -> type[Params]:  # noqa: N802 (the deprecated spelling)
        """Deprecated spelling of :attr:`Algorithm.params_type`."""
        warnings.warn(f"{cls.__qualname__}.Params is deprecated: use params_type", DeprecationWarning, stacklevel=2)
        return cls.params_type  # type: ignore[attr-defined, no-any-return]


class Algorithm(Generic[P], metaclass=_AlgorithmMeta):
    """Base class of every algorithm plugin, generic over its parameters dataclass.

    A subclass names its parameters in the base, ``class PSO(Algorithm[PSOParams])``, so that
    ``self.params`` is a ``PSOParams`` for the type checker and the IDE (``params_type`` is
    derived from it; it may also be set explicitly). It sets ``role`` (``"global"``: explores
    the box from nothing or a population; ``"local"``: refines one start point), may declare
    its own ``stop_reasons`` (name -> ``(category, meaning)``, category ``"converged"``,
    ``"stopped"`` or ``"failed"``; keyed by the class and inherited by its subclasses, so
    another plugin may give the same word another meaning) and implements :meth:`run`. It may
    return those and the built-ins (:data:`optframe.result.STOP_REASONS`), nothing else. It
    never counts evaluations itself: it asks the evaluator, which counts, enforces the budget
    and keeps the best point. It marks each iteration with ``evaluator.iteration()``.

    ``name`` is optional: an instance built from the registry is named by the name it was looked
    up by (so ``Result.method`` is a spec that runs again). The registry stamps every name it
    loads the class under on the class itself (``registered_names``), so a directly built
    instance of a registered class takes that name (the declared ``name`` when it is one of
    them, else the first name loaded); a class the registry never loaded takes its declared
    ``name``, else its class name. The contract never asks the registry.

    ``needs_finite_bounds = True`` (the default) makes the chain refuse infinite bounds before
    the stage runs (:func:`optframe.bounds.require_finite`); the plugin need not check again.

    The deprecated spelling ``Params = XParams`` in a class body still works (with a
    ``DeprecationWarning`` at class creation).

    Parameters
    ----------
    params : Params, optional
        An instance of the class's ``params_type``.
    **kwargs
        Or the parameters by name (checked against their ranges); not both.
    """

    name: str = ""
    #: The names the registry loaded this very class under (stamped by the registry; every
    #: subclass starts with none of its own, so a stamp is never inherited).
    registered_names: ClassVar[tuple[str, ...]] = ()
    params_type: ClassVar[type[Params]] = Params
    role: ClassVar[str] = "global"
    stochastic: ClassVar[bool] = True
    needs_finite_bounds: ClassVar[bool] = True
    stop_reasons: ClassVar[Mapping[str, tuple[str, str]]] = {}
    params: P
    #: The class's ``stop_reasons`` merged with its bases' and validated (set at class creation).
    declared_stop_reasons: ClassVar[Mapping[str, StopReason]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        legacy = cls.__dict__.get("Params")
        if isinstance(legacy, type) and issubclass(legacy, Params):
            warnings.warn(
                f"{cls.__module__}.{cls.__qualname__}: the class variable 'Params' is deprecated; "
                f"subclass Algorithm[{legacy.__name__}] (or set params_type)",
                DeprecationWarning,
                stacklevel=3,
            )
            if "params_type" not in cls.__dict__:
                cls.params_type = legacy
        elif "params_type" not in cls.__dict__:
            derived = _generic_params(cls)
            if derived is not None:
                cls.params_type = derived
        cls.registered_names = ()  # stamped by the registry when it loads this class
        cls.declared_stop_reasons = class_stop_reasons(cls)  # keyed by the class: no global vocabulary

    def __init__(self, params: P | None = None, **kwargs: Any):
        if params is not None and kwargs:
            raise TypeError("pass either a params_type instance or keyword arguments, not both")
        self.name = self.__dict__.get("name") or type(self).default_name()
        ptype = type(self).params_type
        self.params = params if params is not None else ptype.build(self.name, **kwargs)  # type: ignore[assignment]
        if not isinstance(self.params, ptype):
            raise TypeError(f"{self.name}: params must be {ptype.__name__}, got {type(self.params).__name__}")

    @classmethod
    def from_registry(cls, name: str, **kwargs: Any) -> Algorithm[P]:
        """An instance named ``name``, the name it was looked up by (what the chain builds)."""
        self = cls.__new__(cls)
        self.name = name  # read by __init__, so parameter errors name the registered name
        self.__init__(**kwargs)  # type: ignore[misc]
        return self

    @classmethod
    def default_name(cls) -> str:
        """The name of an instance built directly: a name the registry stamped on this class (its
        declared ``name`` when it is one of them, else the first), else the declared ``name``,
        else the class name.
        """
        stamped = cls.registered_names
        if cls.name in stamped or (not stamped and cls.name):
            return cls.name
        return stamped[0] if stamped else cls.__name__

    @classmethod
    def declared_reason(cls, reason: str) -> StopReason:
        """The declaration of ``reason`` for this class: its own ``stop_reasons`` (with its bases')
        first, then the global ones; an undeclared reason fails naming the class.
        """
        return stop_reason(reason, cls.declared_stop_reasons, f"{cls.__module__}.{cls.__qualname__}")

    def configured(self, **changes: Any) -> Algorithm[P]:
        """A new instance of the same class and name with some parameters changed."""
        values = {f.name: getattr(self.params, f.name) for f in dataclasses.fields(self.params)}
        return type(self).from_registry(self.name, **{**values, **changes})

    @abc.abstractmethod
    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        """Minimise through ``evaluator`` from ``start``; return why the run ended.

        A run may also end by a :class:`~optframe.errors.StopRun` signal from the evaluator
        (budget, target, time, callback, non-finite value); let it propagate.
        """

    @property
    def spec(self) -> str:
        """The spec string that rebuilds this configured algorithm."""
        changed = [
            f"{f.name}={getattr(self.params, f.name)!r}"
            for f in dataclasses.fields(self.params)
            if getattr(self.params, f.name) != f.default
        ]
        return f"{self.name}({', '.join(changed)})" if changed else self.name

    @classmethod
    def summary(cls) -> str:
        doc = (cls.__doc__ or "").strip().splitlines()
        return doc[0] if doc else ""

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.spec}>"


def _generic_params(cls: type) -> type[Params] | None:
    """``XParams`` from a base written ``Algorithm[XParams]`` (or ``SomeBase[XParams]``)."""
    for base in cls.__dict__.get("__orig_bases__", ()):
        for arg in get_args(base):
            if isinstance(arg, type) and issubclass(arg, Params):
                return arg
    return None


# --------------------------------------------------------------------- services for plugins
def start_point(evaluator: Evaluator, start: Start, rng: np.random.Generator | None = None) -> np.ndarray:
    """Where a one-point method starts: the best start point; without one, the box centre, or
    (with ``rng``) a uniform draw in the box.

    The centre is ``(l + u) / 2`` where both bounds are finite; along a variable with an
    infinite bound it is the point of ``[l, u]`` nearest to 0 (a deterministic choice, so a
    local method without a start point does not depend on the seed). A uniform draw needs
    finite bounds. Stochastic methods that start from one random point pass their ``rng``.

    Parameters
    ----------
    evaluator : Evaluator
        The run's evaluator (its bounds).
    start : Start
        The stage's start (its best point is used when it has points).
    rng : numpy.random.Generator, optional
        Draw a uniform point instead of taking the centre.

    Returns
    -------
    numpy.ndarray
        The start point ``(n,)``.
    """
    x = start.best()
    if x is not None:
        return x
    lower, upper = evaluator.lower, evaluator.upper
    if rng is not None:
        require_finite(lower, upper, "a uniform start point (started without a start point)")
        drawn: np.ndarray = lower + rng.random(evaluator.n) * (upper - lower)
        return drawn
    finite = np.isfinite(lower) & np.isfinite(upper)
    centre = np.where(finite, 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0)), 0.0)
    return project(centre, lower, upper)


def require_stop_rule(evaluator: Evaluator, who: str, cap: float | None = None) -> None:
    """Refuse a run that nothing would end: no iteration ``cap`` of the stage's own, no budget,
    no time limit. Call it at the start of ``run`` when the stage's cap may be ``None``.

    Parameters
    ----------
    evaluator : Evaluator
        The run's evaluator (its budget and time limit count as stop rules).
    who : str
        The stage's name, for the error message.
    cap : float, optional
        The stage's own iteration cap (None: none).

    Raises
    ------
    ParameterError
        When no rule would end the run.
    """
    if cap is None and math.isinf(evaluator.remaining) and evaluator.max_time is None:
        raise ParameterError(f"{who} never stops by itself: give max_evals, max_time or an iteration cap (max_iter)")
