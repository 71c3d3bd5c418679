"""Box bounds: validation, conversion from the usual user formats, and the one shared
bound-handling policy (projection) that every algorithm uses.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import BoundsError


def check_bounds(lower: Any, upper: Any, n: int | None = None, *,
                 name: str = "problem") -> tuple[np.ndarray, np.ndarray]:
    """Return ``(lower, upper)`` as read-only float arrays of shape ``(n,)``.

    Infinite bounds are allowed (an algorithm that needs finite ones says so); NaN bounds,
    ``lower > upper`` and mismatched shapes are errors that name the offending value.
    """
    try:
        lo = np.array(lower, dtype=float)
        up = np.array(upper, dtype=float)
    except (TypeError, ValueError) as exc:
        raise BoundsError(f"{name}: bounds must be numbers, got lower={lower!r}, upper={upper!r}") from exc
    if n is None:
        if lo.ndim and up.ndim and lo.shape != up.shape:
            raise BoundsError(f"{name}: lower bounds have shape {lo.shape} but upper bounds have shape {up.shape}")
        n = max(lo.size if lo.ndim else 1, up.size if up.ndim else 1)
    if n < 1:
        raise BoundsError(f"{name}: dimension must be at least 1, got {n}")
    lo, up = (_broadcast(b, n, which, name) for b, which in ((lo, "lower"), (up, "upper")))
    for which, b in (("lower", lo), ("upper", up)):
        bad = np.flatnonzero(np.isnan(b))
        if bad.size:
            raise BoundsError(f"{name}: {which} bound {bad[0]} is NaN")
    bad = np.flatnonzero(lo > up)
    if bad.size:
        i = bad[0]
        raise BoundsError(f"{name}: lower bound {float(lo[i])!r} > upper bound {float(up[i])!r} for variable {i}")
    lo.setflags(write=False)
    up.setflags(write=False)
    return lo, up


def _broadcast(b: np.ndarray, n: int, which: str, name: str) -> np.ndarray:
    if b.ndim == 0:
        return np.full(n, float(b))
    if b.shape != (n,):
        raise BoundsError(f"{name}: {which} bounds have shape {b.shape}, expected ({n},)")
    out: np.ndarray = b.copy()
    return out


def parse_bounds(bounds: Any, *, name: str = "problem") -> tuple[np.ndarray, np.ndarray]:
    """Accept bounds as scipy does: a sequence of ``(min, max)`` pairs, one per variable
    (``None`` meaning unbounded), or an object with ``lb`` and ``ub`` (``scipy.optimize.Bounds``).
    """
    if bounds is None:
        raise BoundsError(f"{name}: bounds are required for a plain callable; pass [(lo, hi), ...]")
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        return check_bounds(bounds.lb, bounds.ub, name=name)
    try:
        pairs = [tuple(p) for p in bounds]
    except TypeError as exc:
        raise BoundsError(f"{name}: bounds must be a sequence of (min, max) pairs, got {bounds!r}") from exc
    for i, p in enumerate(pairs):
        if len(p) != 2:
            raise BoundsError(f"{name}: bounds[{i}] = {p!r} is not a (min, max) pair")
    lo = [-np.inf if a is None else a for a, _ in pairs]
    up = [np.inf if b is None else b for _, b in pairs]
    return check_bounds(lo, up, n=len(pairs), name=name)


def require_finite(lower: np.ndarray, upper: np.ndarray, who: str) -> None:
    """Raise a clear error if an algorithm that samples the box gets infinite bounds."""
    if np.isfinite(lower).all() and np.isfinite(upper).all():  # the usual case, checked cheaply
        return
    bad = np.flatnonzero(~(np.isfinite(lower) & np.isfinite(upper)))
    if bad.size:
        i = bad[0]
        raise BoundsError(
            f"{who} needs finite bounds, but variable {i} has bounds [{float(lower[i])}, {float(upper[i])}]"
        )


def project(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The shared bound-handling policy: Euclidean projection onto the box (as ``np.clip``).

    Works on a point ``(n,)`` or a population ``(k, n)``.
    """
    # np.minimum(np.maximum(...)) gives np.clip's values (NaN stays NaN) at about half the
    # per-call cost on small arrays, which matters in population loops.
    out: np.ndarray = np.minimum(np.maximum(x, lower), upper)
    return out
