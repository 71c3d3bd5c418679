r"""Fast elementwise sines and cosines for large batches, from one tangent, computed in place.

Why, twice over:

* numpy (>= 1.25) evaluates float64 ``sin`` and ``cos`` with the scalar C library (about
  19 ns per element on the development machine), while float64 ``tan`` is SIMD-vectorised
  (about 2 ns). With ``t = tan(theta / 2)`` the half-angle identities

  .. math:: \sin\theta = \frac{2t}{1 + t^2}, \qquad
            \cos\theta = \frac{2}{1 + t^2} - 1, \qquad
            \sin^2\theta = \frac{1}{1 + 1/\tan^2\theta}

  give both functions to within about 2 ulp of 1 in absolute terms (checked against
  ``np.sin``/``np.cos`` for ``|theta| <= 1e4``), the accuracy of ``theta`` itself. Near the
  tangent's poles ``t`` is about ``1e16`` and the formulas still give the right limits.
* every fresh ``(k, n)`` temporary of a large batch costs more than the arithmetic on it
  (page faults of newly mapped memory), so the kernels overwrite their argument instead.

Every kernel **overwrites and returns its argument**, which must be a fresh float array owned
by the caller (e.g. ``sin_(np.sqrt(np.abs(X)))``, never ``sin_(X)``). ``sin_squared_``,
``one_minus_cos_`` and ``cos_`` need no other array; ``sin_`` and ``sin_cos_`` one more.

The n-dimensional trigonometric functions (Ackley, Griewank, Levy, Michalewicz, Rastrigin,
Schwefel) use these kernels; the fixed two-dimensional functions keep ``np.sin``/``np.cos``.
"""

from __future__ import annotations

import numpy as np


def sin_squared_(theta: np.ndarray) -> np.ndarray:
    """``sin(theta)**2`` in place; exactly 0 where ``tan(theta) == 0``."""
    np.tan(theta, out=theta)
    np.multiply(theta, theta, out=theta)
    with np.errstate(divide="ignore"):  # 1/0 = inf gives the exact limit 0 below
        np.reciprocal(theta, out=theta)
    theta += 1.0
    return np.reciprocal(theta, out=theta)


def one_minus_cos_(theta: np.ndarray) -> np.ndarray:
    """``1 - cos(theta) = 2 sin^2(theta/2)`` in place, without cancellation near 0."""
    theta *= 0.5
    sin_squared_(theta)
    theta *= 2.0
    return theta


def cos_(theta: np.ndarray) -> np.ndarray:
    """``cos(theta)`` in place."""
    _half_tangent_(theta)
    np.multiply(theta, theta, out=theta)
    theta += 1.0
    np.divide(2.0, theta, out=theta)
    theta -= 1.0
    return theta


def sin_(theta: np.ndarray) -> np.ndarray:
    """``sin(theta)`` in place (one extra temporary)."""
    _half_tangent_(theta)
    d = np.multiply(theta, theta)
    d += 1.0
    theta *= 2.0
    theta /= d
    return theta


def sin_cos_(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin(theta), cos(theta))``; the sine is returned in ``theta``'s memory."""
    _half_tangent_(theta)
    c = np.multiply(theta, theta)
    c += 1.0  # 1 + t^2
    theta *= 2.0
    theta /= c
    np.divide(2.0, c, out=c)
    c -= 1.0
    return theta, c


def _half_tangent_(theta: np.ndarray) -> None:
    theta *= 0.5
    np.tan(theta, out=theta)
