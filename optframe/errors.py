"""Exceptions raised by optframe.

User-facing errors derive from ``ValueError`` or ``TypeError`` so that callers can catch them
with the usual built-in classes. Control-flow signals that end a run (budget, target, time)
derive from :class:`StopRun`; they never escape a run driven by :func:`optframe.minimize` or a
:class:`optframe.Chain`, which turn them into a ``Result`` with the matching ``stop_reason``.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any

import numpy as np


class OptframeError(Exception):
    """Base class of every error optframe raises on purpose."""


class BoundsError(OptframeError, ValueError):
    """Bounds that cannot be used: lower > upper, NaN, wrong shape, or infinite where finite ones are needed."""


class OutOfBoundsError(OptframeError, ValueError):
    """A point given to the evaluator lies outside the problem's bounds (an algorithm bug)."""


class ShapeError(OptframeError, ValueError):
    """An array has the wrong shape for the problem."""


class ObjectiveError(OptframeError, RuntimeError):
    """User code (an objective or gradient) raised; the message names the problem and the point."""

    def __init__(self, message: str, x: np.ndarray | None = None):
        super().__init__(message)
        self.x = x


class CallbackError(OptframeError, RuntimeError):
    """The user's callback raised; the message names the callback and the iteration."""


class UnknownNameError(OptframeError, ValueError):
    """An algorithm, problem or parameter name that is not registered."""


class SpecError(OptframeError, ValueError):
    """A spec string such as ``em(m=10)>mdfp(step=0.5)`` that cannot be parsed."""


class ParameterError(OptframeError, ValueError):
    """A parameter value of the wrong type or out of its allowed range."""


class RegistryError(OptframeError, RuntimeError):
    """The plugin registry is inconsistent (for example, two plugins claim the same name)."""


class StopRun(Exception):
    """Raised by the evaluator to end a run; ``reason`` becomes ``Result.stop_reason``.

    Not an :class:`OptframeError`: it is control flow, caught by the run driver. Algorithms
    must let it propagate (never catch ``Exception`` around evaluator calls without re-raising it).
    The evaluator latches the first signal: an algorithm that swallows it gets the same signal
    again from its next request, and the chain reports the latched reason whatever the
    algorithm returns.
    """

    reason = "stopped"

    def __init__(self, message: str = ""):
        super().__init__(message or self.reason)


class BudgetExhausted(StopRun):
    reason = "budget"


class TargetReached(StopRun):
    reason = "target"


class TimeLimitReached(StopRun):
    reason = "time"


class CallbackStop(StopRun):
    reason = "callback"


class NonFiniteStop(StopRun):
    """NaN or infinity under ``nonfinite="stop"``."""

    reason = "nonfinite"

    def __init__(self, message: str, x: np.ndarray, value: Any):
        super().__init__(message)
        self.x = x
        self.value = value


def format_point(x: np.ndarray, max_items: int = 8) -> str:
    """Short, exact-enough rendering of a point for error messages."""
    x = np.asarray(x, dtype=float).ravel()
    items = ", ".join(f"{v:.17g}" for v in x[:max_items])
    more = f", ... ({x.size} values)" if x.size > max_items else ""
    return f"[{items}{more}]"


def suggest(name: str, choices: Iterable[str], what: str) -> str:
    """Message for an unknown ``name`` with the closest match and the valid choices."""
    choices = sorted(choices)
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.5)
    hint = f"; did you mean {close[0]!r}?" if close else "."
    valid = ", ".join(choices) if choices else "(none)"
    return f"unknown {what} {name!r}{hint} Valid {what}s: {valid}"
