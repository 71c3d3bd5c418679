"""Box bounds: validation, conversion from the usual user formats, the one shared
bound-handling policy (projection) that every algorithm uses, and the exact, cheap membership
tests the evaluator runs on every point it hands out (:class:`BoxCheck`).
"""

from __future__ import annotations

import operator
from typing import Any

import numpy as np

from .errors import BoundsError


def check_bounds(
    lower: Any, upper: Any, n: int | None = None, *, name: str = "problem"
) -> tuple[np.ndarray, np.ndarray]:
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


# --------------------------------------------------------------------- membership (the evaluator's hot path)
_SMALL_N = 32  # up to this many numbers, Python comparisons beat numpy's per-call cost
_CACHE_ELEMENTS = 1 << 20  # batches up to this many numbers get cached (k, n) bounds
_CACHE_SIZES = 8  # batch sizes remembered (a population method uses one or two)
_greater_equal, _less_equal = np.greater_equal, np.less_equal  # (bound once: called on every batch)


class BoxCheck:
    """Exact tests that points lie in the box ``[lower, upper]`` (NaN lies outside), at the
    lowest per-call cost: the evaluator runs one on every batch and every point.

    On small arrays numpy's per-call costs dominate: broadcasting an ``(n,)`` operand costs
    more than the comparisons, and so do reductions such as ``.all()`` and even a byte search.
    So a batch of ``k`` points is compared against full ``(k, n)`` copies of the bounds, kept
    for the last few ``k`` (:meth:`shaped`), and each boolean result is compared as bytes with
    a row of ones (about a third of the cost of ``((X >= lower) & (X <= upper)).all()``). A
    point of up to ``_SMALL_N`` numbers is compared in Python.
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray):
        self.lower, self.upper = lower, upper
        self._lower_list, self._upper_list = lower.tolist(), upper.tolist()
        self._cache: dict[int, tuple[np.ndarray, np.ndarray, bytes]] = {}

    def contains(self, X: np.ndarray) -> bool:
        """Whether every row of the batch ``X`` ``(k, n)`` lies in the box."""
        cached = self._cache.get(X.shape[0]) or self._shape(X.shape[0])
        if cached is None:  # too large to cache: the plain test (its reductions cost little here)
            return bool(_greater_equal(X, self.lower).all() and _less_equal(X, self.upper).all())
        lower, upper, ones = cached
        return bool(_greater_equal(X, lower).tobytes() == ones and _less_equal(X, upper).tobytes() == ones)

    def contains_point(self, x: np.ndarray) -> bool:
        """Whether the point ``x`` ``(n,)`` lies in the box."""
        if x.size <= _SMALL_N:
            xl = x.tolist()
            return all(map(operator.le, self._lower_list, xl)) and all(map(operator.le, xl, self._upper_list))
        return bool(((x >= self.lower) & (x <= self.upper)).all())

    def shaped(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The bounds as read-only ``(k, n)`` arrays ``(lower, upper)``: cached copies up to
        ``_CACHE_ELEMENTS`` numbers, broadcast views beyond.
        """
        cached = self._cache.get(k) or self._shape(k)
        if cached is None:
            shape = (k, self.lower.size)
            return np.broadcast_to(self.lower, shape), np.broadcast_to(self.upper, shape)
        return cached[0], cached[1]

    def _shape(self, k: int) -> tuple[np.ndarray, np.ndarray, bytes] | None:
        """Cache the ``(k, n)`` bounds and the bytes of an all-True ``(k, n)`` result (None: too large)."""
        shape = (k, self.lower.size)
        if k * self.lower.size > _CACHE_ELEMENTS:
            return None
        lower, upper = np.empty(shape), np.empty(shape)
        lower[...], upper[...] = self.lower, self.upper
        lower.setflags(write=False)
        upper.setflags(write=False)
        if len(self._cache) >= _CACHE_SIZES:
            self._cache.clear()
        self._cache[k] = entry = lower, upper, np.ones(shape, dtype=bool).tobytes()
        return entry
