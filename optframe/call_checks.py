"""What the evaluator checks of one call to the problem, and the errors it raises about it.

Plain functions of the call's arrays (no evaluator state), so the checks are cheap to read and
each message is built in one place: a point outside the box names the variable, its value and
the bounds; an objective that raised names the point (and the batch it was in).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ObjectiveError, OutOfBoundsError, format_point


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite, cheaply: a finite sum proves it with one
    reduction; only a non-finite sum (which overflow alone can also give) is checked in full.
    """
    return math.isfinite(float(np.add.reduce(a, axis=None))) or bool(np.isfinite(a).all())


def single_value(values: Any) -> float:
    """The one value of a one-point call (``(1,)`` by the contract; anything of size 1 is taken)."""
    if type(values) is np.ndarray and values.shape == (1,):
        return float(values[0])
    return float(np.asarray(values).reshape(-1)[0])


def single_gradient(G: Any, n: int) -> np.ndarray:
    """The one gradient ``(n,)`` of a one-point call (``(1, n)`` by the contract)."""
    if type(G) is np.ndarray and G.dtype == np.float64 and G.shape == (1, n):
        row: np.ndarray = G[0]
        return row
    return np.asarray(G, dtype=float).reshape(n)


def out_of_bounds_error(name: str, stage: str, X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> OutOfBoundsError:
    """The error for the first point of ``X`` outside ``[lower, upper]``, naming its variable."""
    bad = ~((X >= lower) & (X <= upper))
    row, col = np.argwhere(bad)[0]
    return OutOfBoundsError(
        f"{name}: point {format_point(X[row])} is outside the bounds: variable {col} = "
        f"{float(X[row, col])!r} not in [{float(lower[col])!r}, {float(upper[col])!r}]"
        + (f" (stage {stage!r})" if stage else "")
    )


def objective_error(name: str, exc: Exception, X: np.ndarray) -> ObjectiveError:
    """The error for an objective that raised ``exc`` on the batch ``X``, naming its first point."""
    where = f"x = {format_point(X[0])}" + (f" (in a batch of {X.shape[0]})" if X.shape[0] > 1 else "")
    return ObjectiveError(f"{name}: objective raised {type(exc).__name__}: {exc} at {where}", X[0])
