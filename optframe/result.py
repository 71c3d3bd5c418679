"""Run results, stopping rules and what a callback receives at each iteration."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import asdict, dataclass, field
from typing import Any, Literal, overload

import numpy as np

from .errors import ParameterError, RegistryError

#: The three kinds of stop reason: the algorithm met its own convergence test (``converged``),
#: a rule outside the algorithm ended it (``stopped``: budget, cap, time, callback), or it
#: could not go on (``failed``). Without a problem's own judge, ``success`` means ``converged``.
StopCategory = Literal["converged", "stopped", "failed"]
CATEGORIES: tuple[StopCategory, ...] = ("converged", "stopped", "failed")


@dataclass(frozen=True)
class StopReason:
    """A declared stop reason: its category and a one-line meaning (the start of ``Result.message``).

    Attributes
    ----------
    category : {"converged", "stopped", "failed"}
        How a stage that ends with it ended (never a claim of global success).
    doc : str
        Its meaning in one line.
    source : str
        Who declared it (``"python"``, a plugin's module, ...).
    """

    category: StopCategory
    doc: str
    source: str = "optframe"


#: The framework's own stop reasons: the signals of the evaluator (budget, target, time,
#: callback, nonfinite) and the words every algorithm may use. No class may give one of them
#: another category.
_BUILTINS: dict[str, StopReason] = {
    "budget": StopReason("stopped", "the evaluation budget was spent"),
    "max_iter": StopReason("stopped", "the iteration cap was reached"),
    "gtol": StopReason("converged", "the gradient norm fell below gtol"),
    "target": StopReason("converged", "the best value reached the target"),
    "time": StopReason("stopped", "the wall-time limit was reached"),
    "callback": StopReason("stopped", "the callback asked to stop"),
    "stopped": StopReason("stopped", "a stop signal ended the run"),
    "nonfinite": StopReason("failed", "the objective or gradient returned NaN or infinity"),
    "converged": StopReason("converged", "the algorithm's own convergence test passed"),
    "xtol": StopReason("converged", "steps became smaller than xtol"),
    "ftol": StopReason("converged", "improvements became smaller than ftol"),
    "stalled": StopReason("failed", "the algorithm could make no further progress"),
}
#: The global vocabulary: the built-ins and what :func:`declare_stop_reason` added. A class's
#: own ``stop_reasons`` are not here: they are keyed by the class (:func:`class_stop_reasons`).
_REASONS: dict[str, StopReason] = dict(_BUILTINS)


def checked_stop_reason(name: str, category: str, doc: str, source: str) -> StopReason:
    """A declaration, validated: ``name`` an identifier, ``category`` one of :data:`CATEGORIES`,
    and a built-in's category never changed (a same-category declaration keeps the built-in).
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError(f"{source}: a stop reason must be an identifier, got {name!r}")
    if category not in CATEGORIES:
        raise ParameterError(
            f"{source}: stop reason {name!r}: category must be one of {', '.join(CATEGORIES)}; got {category!r}"
        )
    known = _BUILTINS.get(name)
    if known is not None:
        _refuse_another_category(name, known, category, source)
        return known
    return StopReason(category, doc, source)


def _refuse_another_category(name: str, known: StopReason, category: str, source: str) -> None:
    """A global reason keeps one category: declaring it with another is refused, naming both."""
    if known.category != category:
        raise RegistryError(
            f"stop reason {name!r} is already declared as {known.category!r} by {known.source}; "
            f"{source} declares it {category!r}"
        )


def declare_stop_reason(name: str, category: str, doc: str, *, source: str = "python") -> None:
    """Declare a global stop reason: one that any stage may return, like the built-ins.

    A plugin declares its own reasons in its class instead, with the class variable
    ``stop_reasons = {"swarm_collapsed": ("converged", "the swarm collapsed")}``: those are
    keyed by the class (inherited by subclasses), so two plugins may give one word two
    meanings. A global reason is one word with one meaning for the whole process: declaring a
    known global name again with the same category is allowed, with another it is an error.

    Parameters
    ----------
    name : str
        The stop reason, e.g. ``"swarm_collapsed"``.
    category : {"converged", "stopped", "failed"}
        How a stage that ends with it ended.
    doc : str
        Its meaning in one line.
    source : str
        Who declares it (shown in error messages).
    """
    declared = checked_stop_reason(name, category, doc, source)
    known = _REASONS.get(name)
    if known is not None:
        _refuse_another_category(name, known, category, source)
        return
    _REASONS[name] = declared


def stop_reason(name: str, own: Mapping[str, StopReason] | None = None, who: str = "") -> StopReason:
    """The declaration of ``name``: among ``own`` (a class's reasons, which win) and the global
    ones. An unknown name fails naming ``who`` and listing the valid ones.
    """
    own = own or {}
    if isinstance(name, str):
        found = own.get(name) or _REASONS.get(name)
        if found is not None:
            return found
    valid = ", ".join(sorted({*own, *_REASONS}))
    by = f"{who} returned " if who else ""
    raise ParameterError(
        f"{by}unknown stop reason {name!r}: declare it with the class variable stop_reasons "
        f"(or optframe.declare_stop_reason) as converged, stopped or failed. Valid stop reasons: {valid}"
    )


def class_stop_reasons(cls: type) -> dict[str, StopReason]:
    """The stop reasons ``cls`` declares in ``stop_reasons``, merged along its MRO (a
    subclass's declaration of a word wins over its base's), each validated.
    """
    merged: dict[str, StopReason] = {}
    for klass in reversed(cls.__mro__):
        source = f"{klass.__module__}.{klass.__qualname__}"
        for reason, (category, doc) in klass.__dict__.get("stop_reasons", {}).items():
            merged[reason] = checked_stop_reason(reason, category, doc, source)
    return merged


class _Reasons(Mapping[str, str]):
    """Read-only live view: every global stop reason -> its meaning."""

    def __getitem__(self, name: str) -> str:
        return _REASONS[name].doc

    def __iter__(self) -> Iterator[str]:
        return iter(_REASONS)

    def __len__(self) -> int:
        return len(_REASONS)


class _Converged(AbstractSet[str]):
    """Read-only live view: the global stop reasons of category ``converged``."""

    def __contains__(self, name: object) -> bool:
        reason = _REASONS.get(name) if isinstance(name, str) else None
        return reason is not None and reason.category == "converged"

    def __iter__(self) -> Iterator[str]:
        return (k for k, r in _REASONS.items() if r.category == "converged")

    def __len__(self) -> int:
        return sum(1 for _ in self)


#: The global stop reasons with their meaning (the built-ins and those of
#: :func:`declare_stop_reason`; a live view). A class's own reasons are
#: :meth:`Algorithm.declared_reason <optframe.algorithm.Algorithm.declared_reason>`'s.
STOP_REASONS: Mapping[str, str] = _Reasons()
#: The global stop reasons that mean an algorithm converged by its own criterion (a live view).
CONVERGED: AbstractSet[str] = _Converged()


@dataclass
class Result:
    """The outcome of a run; field names follow ``scipy.optimize.OptimizeResult``.

    ``success`` is the framework's judge (never an algorithm's claim): the problem's test of
    ``x`` when it knows its optimum (``f_star``), else ``fun <= target`` when a target was given,
    else ``None`` (nothing can tell a global minimum; ``stop_reason`` says why the run ended).
    ``x`` and ``fun`` are the best point found and its value (over all stages), ``stages`` the
    per-stage results of a hybrid (empty for a single algorithm), ``trace`` an ``(m, 2)`` array
    of ``(nfev, best f)`` at each improvement.

    Attributes
    ----------
    x : numpy.ndarray
        The best point found.
    fun : float
        Its value.
    nfev, njev, nit : int
        Evaluations, gradient evaluations and iterations, counted by the evaluator.
    success : bool or None
        The framework's judge (see above).
    message : str
        Why the run ended, in words.
    time : float
        Wall time of the run (s).
    stop_reason : str
        Why the run ended (a declared stop reason).
    trace : numpy.ndarray
        ``(m, 2)``: ``(nfev, best f)`` at each improvement.
    stages : list of Result
        The per-stage results of a chain.
    method : str
        The spec of the algorithm that ran (a spec that runs again).
    problem : str
        The problem's name.
    population, population_f : numpy.ndarray, optional
        The final population and its values, when the last stage keeps one.
    """

    x: np.ndarray
    fun: float
    nfev: int
    njev: int
    nit: int
    success: bool | None
    message: str
    time: float
    stop_reason: str
    trace: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    stages: list[Result] = field(default_factory=list)
    method: str = ""
    problem: str = ""
    population: np.ndarray | None = field(default=None, repr=False)
    population_f: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.success = None if self.success is None else bool(self.success)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists, floats) for JSON and pandas rows; population omitted."""
        d = asdict(self)
        d.pop("population"), d.pop("population_f")
        d["x"] = None if self.x is None else np.asarray(self.x).tolist()
        d["trace"] = np.asarray(self.trace).tolist()
        d["stages"] = [s.to_dict() for s in self.stages]
        d["fun"] = _plain(self.fun)
        return d

    def __str__(self) -> str:
        lines = [
            f"{k:>12}: {v}"
            for k, v in (
                ("method", self.method),
                ("problem", self.problem),
                ("success", self.success),
                ("stop_reason", self.stop_reason),
                ("message", self.message),
                ("fun", self.fun),
                ("x", np.array2string(np.asarray(self.x), precision=10)),
                ("nfev", self.nfev),
                ("njev", self.njev),
                ("nit", self.nit),
                ("time", f"{self.time:.4g} s"),
            )
        ]
        return "\n".join(lines)


def _plain(v: float) -> float | None:
    return None if v is None or math.isnan(v) else float(v)


@dataclass(frozen=True)
class Stopping:
    """Stopping rules of a run.

    ``max_evals``, ``max_time`` and ``target`` hold for the whole run (all stages share them);
    ``max_iter`` caps every stage's own iteration limit and ``gtol``, when given, overrides the
    stages' gradient tolerance.

    Attributes
    ----------
    max_evals : int, optional
        The evaluation budget of the whole run (exact).
    max_iter : int, optional
        A cap on every stage's iterations.
    gtol : float, optional
        The stages' gradient tolerance.
    target : float, optional
        End the run once the best value is at most this.
    max_time : float, optional
        End the run after this many seconds.
    """

    max_evals: int | None = None
    max_iter: int | None = None
    gtol: float | None = None
    target: float | None = None
    max_time: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_evals", "max_iter"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1):
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        for name in ("gtol", "max_time"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < math.inf):
                raise ValueError(f"{name} must be a positive number (finite), got {v!r}")
        if self.target is not None and not (isinstance(self.target, (int, float)) and math.isfinite(self.target)):
            raise ValueError(f"target must be a finite number, got {self.target!r}")

    @overload
    def iteration_cap(self, own: int) -> int: ...
    @overload
    def iteration_cap(self, own: int | None) -> int | None: ...
    def iteration_cap(self, own: int | None) -> int | None:
        """The effective iteration cap of a stage whose own limit is ``own``."""
        caps = [c for c in (own, self.max_iter) if c is not None]
        return min(caps) if caps else None

    def gradient_tolerance(self, own: float) -> float:
        return own if self.gtol is None else self.gtol


@dataclass(frozen=True)
class IterationInfo:
    """What a callback receives at the end of each iteration of any algorithm.

    Attributes
    ----------
    nit, nfev, njev : int
        Iterations, function evaluations and gradient calls of the run so far.
    x : ndarray or None
        The point the algorithm reports for this iteration (the run's best when it gives none).
    fun : float
        Its value.
    stage : str
        The spec of the running stage (``""`` outside a chain).
    """

    nit: int
    nfev: int
    njev: int
    x: np.ndarray | None
    fun: float
    stage: str
