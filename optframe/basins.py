"""Basin memory: where the local searches of a run started and ended, shared by all its stages.

Multi-level single linkage (MLSL; Rinnooy Kan & Timmer 1987, "Stochastic global optimization
methods. Part II: Multi level methods", Math. Programming 39, 57-78) starts a local search from
a sample point only if no better sample point and no local minimum already found lies within
the *critical distance*

    r_k = pi^(-1/2) * (Gamma(1 + n/2) * m(S) * sigma * ln(k) / k)^(1/n)

of it, where ``k`` is the number of points sampled so far, ``m(S)`` the Lebesgue measure of the
box and ``sigma > 0`` a constant (their Theorem 8: with ``sigma > 4`` only finitely many local
searches start, with probability 1, however long the run; smaller values start more). Distances
are measured in the box scaled to the unit cube (``m(S) = 1``), so a badly scaled box does not
favour one variable.

:class:`BasinMemory` keeps the start and end points of every local search of a run (with their
values) and answers whether a new start lies within ``r_k`` of one of them that is at least as
good (MLSL's single-linkage test: a start better than every remembered point near it lies in
a basin not yet descended, so it is searched). The chain driver consults it for any
stage given the chain option ``memory`` (``bfgs(top=4, memory=True)``), so every local stage,
third-party ones included, can use it without code of its own.
"""

from __future__ import annotations

import math

import numpy as np

#: MLSL's sigma when the chain option is ``memory=True``. Rinnooy Kan & Timmer's guarantee of
#: finitely many searches needs sigma > 4; in 10 dimensions that radius is about half of the
#: unit cube's side after 10,000 samples, which forbids most new starts in a finite budget, so
#: the default is the smaller 2 (their Theorem 7 still gives every basin a search eventually).
DEFAULT_SIGMA = 2.0


def critical_distance(n: int, k: int, sigma: float = DEFAULT_SIGMA) -> float:
    """Rinnooy Kan & Timmer's ``r_k`` in the unit cube (``m(S) = 1``) after ``k`` samples."""
    if k < 2:
        return math.inf
    log_volume = math.lgamma(1 + n / 2) + math.log(sigma * math.log(k) / k)
    return math.exp(log_volume / n) / math.sqrt(math.pi)


class BasinMemory:
    """Start and end points of the local searches of one run, in unit-cube coordinates.

    Parameters
    ----------
    lower, upper : arrays ``(n,)``
        The box; an infinite side is scaled by 1 (the point's own units).
    sigma : float
        MLSL's constant in the critical distance (see the module docstring).
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray, sigma: float = DEFAULT_SIGMA):
        if not sigma > 0:
            raise ValueError(f"basin memory: sigma must be positive, got {sigma!r}")
        width = np.asarray(upper, dtype=float) - np.asarray(lower, dtype=float)
        self.origin: np.ndarray = np.where(np.isfinite(lower), lower, 0.0)
        self.scale: np.ndarray = np.where(np.isfinite(width) & (width > 0), width, 1.0)
        self.n = width.size
        self.sigma = float(sigma)
        self._points: list[np.ndarray] = []
        self._values: list[float] = []

    def __len__(self) -> int:
        return len(self._points)

    def _unit(self, x: np.ndarray) -> np.ndarray:
        unit: np.ndarray = (np.asarray(x, dtype=float) - self.origin) / self.scale
        return unit

    def add(self, x: np.ndarray | None, f: float | None = None) -> None:
        """Remember a start or end point of a local search and its value (``None``: unknown,
        taken as ``-inf``, so it blocks every start near it); ``x=None`` is skipped.
        """
        if x is not None and np.all(np.isfinite(x)):
            self._points.append(self._unit(x))
            self._values.append(-np.inf if f is None else float(f))

    def radius(self, samples: int) -> float:
        """The critical distance after ``samples`` evaluations."""
        return critical_distance(self.n, samples, self.sigma)

    def is_new(self, x: np.ndarray, samples: int, f: float | None = None) -> bool:
        """Whether a start ``x`` (value ``f``; ``None``: unknown) may be searched: no remembered
        point at least as good as ``f`` lies within ``r_k`` (``k = samples``) of it.
        """
        if not self._points:
            return True
        d2 = np.sum((np.asarray(self._points) - self._unit(x)) ** 2, axis=1)
        near = d2 <= self.radius(samples) ** 2
        if f is not None:
            near &= np.asarray(self._values) <= f
        return not bool(near.any())
