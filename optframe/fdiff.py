"""Central finite differences that stay inside the bounds: the gradient the evaluator supplies,
counted, when a problem has none.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

_FD_STEP = np.finfo(float).eps ** (1 / 3)  # optimal relative step for central differences


def central_difference(
    batch: Callable[[np.ndarray], np.ndarray], x: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """The gradient at ``x`` from one call ``batch(points (2n, n))``: central differences with
    relative steps ``eps^(1/3) max(1, |x|)``, one-sided at a bound, 0 for a fixed variable
    (``lower == upper``). Every point lies inside ``[lower, upper]``.
    """
    n = x.shape[0]
    h = _FD_STEP * np.maximum(1.0, np.abs(x))
    fwd = np.minimum(h, upper - x)
    bwd = np.minimum(h, x - lower)
    degenerate = (fwd <= 0) & (bwd <= 0)
    fwd[degenerate] = bwd[degenerate] = 0.0
    points = np.concatenate([x + np.diag(fwd), x - np.diag(bwd)])
    values = batch(np.clip(points, lower, upper))
    span = fwd + bwd
    span[degenerate] = 1.0
    g: np.ndarray = (values[:n] - values[n:]) / span
    g[degenerate] = 0.0
    return g
