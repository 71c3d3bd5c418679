"""The algorithm contract: a parameters dataclass and one ``run`` method on an evaluator."""

from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .errors import OutOfBoundsError, ShapeError, format_point
from .evaluator import Evaluator
from .params import Params
from .result import Stopping


@dataclass
class Start:
    """Where a stage starts: nothing, one point, or a population (``points`` is ``(m, n)``).

    ``values`` holds the objective values of ``points`` when they are already known (a previous
    stage evaluated them), so a stage need not spend evaluations on them again.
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
        return self.points is None or len(self.points) == 0

    def best(self) -> np.ndarray | None:
        """The best known start point (the first one when values are unknown)."""
        if self.empty:
            return None
        if self.values is None:
            return self.points[0].copy()
        return self.points[int(np.argmin(self.values))].copy()

    def ranked(self) -> Start:
        """The same points, best first (order kept when values are unknown)."""
        if self.empty or self.values is None:
            return self
        order = np.argsort(self.values, kind="stable")
        return Start(self.points[order], self.values[order])

    def population(self, m: int, rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """``m`` points: the start points (best first, at most ``m``) topped up uniformly in the box."""
        fill_count = m if self.empty else m - min(m, len(self.points))
        fill = lower + rng.random((fill_count, lower.size)) * (upper - lower)
        return fill if self.empty else np.concatenate([self.ranked().points[:m], fill])


@dataclass
class Outcome:
    """What a stage's ``run`` returns when it ends by its own rule (not by a StopRun signal)."""

    stop_reason: str
    message: str = ""
    population: np.ndarray | None = None
    population_f: np.ndarray | None = None


class Algorithm(abc.ABC):
    """Base class of every algorithm plugin.

    A subclass sets ``name``, ``Params`` (a :class:`~optframe.params.Params` dataclass) and
    ``role`` (``"global"``: explores the box from nothing or a population; ``"local"``: refines
    one start point), and implements :meth:`run`. It never counts evaluations itself: it asks
    the evaluator, which counts, enforces the budget and keeps the best point. It marks each
    iteration with ``evaluator.iteration()``.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params
    role: ClassVar[str] = "global"
    stochastic: ClassVar[bool] = True
    needs_finite_bounds: ClassVar[bool] = True

    def __init__(self, params: Params | None = None, **kwargs: Any):
        if params is not None and kwargs:
            raise TypeError("pass either a Params instance or keyword arguments, not both")
        self.params = params if params is not None else self.Params.build(self.name or type(self).__name__, **kwargs)
        if not isinstance(self.params, self.Params):
            raise TypeError(f"{self.name}: params must be {self.Params.__name__}, got {type(self.params).__name__}")

    @abc.abstractmethod
    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        """Minimise through ``evaluator`` from ``start``; return why the run ended.

        A run may also end by a :class:`~optframe.errors.StopRun` signal from the evaluator
        (budget, target, time, callback, non-finite value); let it propagate.
        """

    @property
    def spec(self) -> str:
        """The spec string that rebuilds this configured algorithm."""
        changed = [f"{f.name}={getattr(self.params, f.name)!r}" for f in dataclasses.fields(self.params)
                   if getattr(self.params, f.name) != f.default]
        return f"{self.name}({', '.join(changed)})" if changed else self.name

    @classmethod
    def summary(cls) -> str:
        doc = (cls.__doc__ or "").strip().splitlines()
        return doc[0] if doc else ""

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.spec}>"
