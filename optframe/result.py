"""Run results and stopping rules."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

#: Stop reasons that mean an algorithm converged by its own criterion.
CONVERGED = frozenset({"gtol", "target", "converged", "xtol", "ftol"})

#: Every stop reason optframe uses, with its meaning.
STOP_REASONS = {
    "budget": "the evaluation budget was spent",
    "max_iter": "the iteration cap was reached",
    "gtol": "the gradient norm fell below gtol",
    "target": "the best value reached the target",
    "time": "the wall-time limit was reached",
    "callback": "the callback asked to stop",
    "nonfinite": "the objective or gradient returned NaN or infinity",
    "converged": "the algorithm's own convergence test passed",
    "xtol": "steps became smaller than xtol",
    "ftol": "improvements became smaller than ftol",
    "stalled": "the algorithm could make no further progress",
}


@dataclass
class Result:
    """The outcome of a run; field names follow ``scipy.optimize.OptimizeResult``.

    ``success`` is the framework's judge (never an algorithm's claim): the problem's test of
    ``x`` when it knows its optimum (``f_star``), else ``fun <= target`` when a target was given,
    else ``None`` (nothing can tell a global minimum; ``stop_reason`` says why the run ended).
    ``x`` and ``fun`` are the best point found and its value (over all stages), ``stages`` the
    per-stage results of a hybrid (empty for a single algorithm), ``trace`` an ``(m, 2)`` array
    of ``(nfev, best f)`` at each improvement.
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
        lines = [f"{k:>12}: {v}" for k, v in (
            ("method", self.method), ("problem", self.problem), ("success", self.success),
            ("stop_reason", self.stop_reason), ("message", self.message), ("fun", self.fun),
            ("x", np.array2string(np.asarray(self.x), precision=10)), ("nfev", self.nfev),
            ("njev", self.njev), ("nit", self.nit), ("time", f"{self.time:.4g} s"))]
        return "\n".join(lines)


def _plain(v: float) -> float | None:
    return None if v is None or math.isnan(v) else float(v)


@dataclass(frozen=True)
class Stopping:
    """Stopping rules of a run.

    ``max_evals``, ``max_time`` and ``target`` hold for the whole run (all stages share them);
    ``max_iter`` caps every stage's own iteration limit and ``gtol``, when given, overrides the
    stages' gradient tolerance.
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

    def iteration_cap(self, own: int | None) -> int | None:
        """The effective iteration cap of a stage whose own limit is ``own``."""
        caps = [c for c in (own, self.max_iter) if c is not None]
        return min(caps) if caps else None

    def gradient_tolerance(self, own: float) -> float:
        return own if self.gtol is None else self.gtol
