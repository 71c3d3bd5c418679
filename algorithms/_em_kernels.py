"""Compiled kernels of EM's iteration: charges (Eq. 6), total forces (Eq. 7) and the move (Eq. 8)
of Yin, Wang & Wei (2011), Sec. 2, for :mod:`optframe.algorithms.em`.

Why compiled: on EM's populations (10-20 points, a few dimensions) one iteration of Eqs. 6-8
in numpy is some 35 array calls of 0.3-1.8 us each, whatever the size, about 22 us against
~2 us of arithmetic; these loops are that arithmetic. They are the only implementation (the
tests check them against a numpy transcription of the equations). The kernels never call
the objective: EM draws its random numbers in Python, from the run's generator, and hands
the moved points to the evaluator itself.

Numerics: every sum runs in index order (``j = 0, 1, ...``, ``k = 0, 1, ...``) in plain IEEE
double arithmetic (no fastmath, no reassociation), so the results do not depend on the machine's
vector width or BLAS, as numpy's ``einsum``/``vecmat`` reductions did.

``cache=True``: the machine code is written beside this file in ``__pycache__`` (or, where
that is not writable, in numba's user cache; ``NUMBA_CACHE_DIR`` overrides both), so only
the first process after an install or a change pays the compilation.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: The smallest normal double: ``1 / _TINY`` is still finite (the clamp of a zero distance).
_TINY = float(np.finfo(float).tiny)


@numba.njit(cache=True)
def charges(f: np.ndarray, n: int) -> np.ndarray:  # pragma: no cover - compiled
    """Eq. 6: ``q^i = exp(-n (f_i - f_best) / sum_k (f_k - f_best))``, ``f_best = min f``.

    When every value equals the best (a zero denominator) all charges are 1; a value ``+inf``
    gets charge 0 and is left out of the denominator (if every value is ``+inf``, all are
    equal: all charges 1).
    """
    m = f.size
    q = np.ones(m)
    f_best = f.min()
    if f_best == math.inf:
        return q
    total = 0.0
    for i in range(m):
        if f[i] != math.inf:
            total += f[i] - f_best
    for i in range(m):
        if f[i] == math.inf:
            q[i] = 0.0
        elif total > 0.0:
            # -n (diff / total): diff / total <= 1, so no overflow when total is tiny (denormal)
            q[i] = math.exp((f[i] - f_best) / total * -n)
    return q


@numba.njit(cache=True)
def total_force(X: np.ndarray, f: np.ndarray, q: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Eq. 7: ``F^i = sum_{j != i} s_ij (theta^j - theta^i) q^i q^j / ||theta^j - theta^i||^2``.

    ``s_ij = +1`` (``j`` attracts ``i``) when ``f_j < f_i``, ``-1`` (repulsion) otherwise, ties
    included (Eq. 7's "others"). Coincident points exert no force on each other: their squared
    distance is clamped to the smallest normal double, so the weight stays finite and
    multiplies a zero difference.
    """
    m, n = X.shape
    F = np.zeros((m, n))
    d = np.empty(n)
    for i in range(m):
        for j in range(m):
            if j == i:
                continue
            d2 = 0.0
            for k in range(n):
                d[k] = X[j, k] - X[i, k]
                d2 += d[k] * d[k]
            w = q[i] / max(d2, _TINY)
            w *= q[j] if f[j] < f[i] else -q[j]
            for k in range(n):
                F[i, k] += w * d[k]
    return F


@numba.njit(cache=True)
def move(
    X: np.ndarray,
    F: np.ndarray,
    lam: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    Y: np.ndarray,
    moved: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Eq. 8 on rows ``1..m-1`` (row 0, the best point, stays): ``theta + lambda F/||F|| R_NG``.

    ``lambda_i F_k/||F|| R_NG,k`` is ``lambda_i |F_k|/||F|| (b_k - theta_k)`` with ``b_k`` the
    bound the force component points to (upper where ``F_k > 0``, lower otherwise), so a moved
    point lies between ``theta`` and that bound; the clamp to the box only removes rounding.
    A point with zero force stays put.

    Writes the new population into ``Y`` (``(m, n)``) and the indices of the rows that moved
    (the ones the caller evaluates), in increasing order, into ``moved[:count]`` (``moved``
    holds at least ``m - 1`` integers); returns ``count``. (Output arguments, not returned
    arrays: handing a new array back to Python costs more than this whole loop.)
    """
    m, n = X.shape
    count = 0
    Y[0] = X[0]
    for i in range(1, m):
        # F/||F|| computed as u/||u|| with u = F / max_k |F_k|: squaring u can neither overflow
        # (forces between nearly coincident points reach ~1e154) nor underflow
        scale = 0.0
        for k in range(n):
            scale = max(scale, abs(F[i, k]))
        if scale == 0.0:
            Y[i] = X[i]
            continue
        s2 = 0.0
        for k in range(n):
            u = F[i, k] / scale
            s2 += u * u
        c = lam[i] / math.sqrt(s2)  # lambda / ||u||, with 1 <= ||u|| <= sqrt(n)
        for k in range(n):
            b = upper[k] if F[i, k] > 0.0 else lower[k]
            y = X[i, k] + abs(F[i, k] / scale) * c * (b - X[i, k])
            Y[i, k] = min(max(y, lower[k]), upper[k])
        moved[count] = i
        count += 1
    return count


@numba.njit(cache=True)
def step(
    X: np.ndarray,
    f: np.ndarray,
    lam: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    Y: np.ndarray,
    moved: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """One EM iteration's arithmetic, Eqs. 6-8, in one call: the three kernels composed in
    compiled code, ``move(X, total_force(X, f, charges(f, n)), lam, lower, upper, Y, moved)``
    with ``n`` the dimension; returns the number of moved rows.
    """
    return move(X, total_force(X, f, charges(f, X.shape[1])), lam, lower, upper, Y, moved)


# ----------------------------------------------------------------- Birbil & Fang's local search
# The search itself (which points, the random draws, the evaluations) stays in
# :func:`optframe.algorithms.em.local_search`; these two loops are the arithmetic of one trial
# on the points still trying coordinate ``k``: ``rows[:count]``, with directions ``sign[:count]``.


@numba.njit(cache=True)
def trial_points(
    X: np.ndarray,
    rows: np.ndarray,
    sign: np.ndarray,
    count: int,
    k: int,
    r: np.ndarray,
    length: float,
    lower: np.ndarray,
    upper: np.ndarray,
    Y: np.ndarray,
) -> None:  # pragma: no cover
    """Fill ``Y[:count]`` with the trial points ``y = x`` with ``y_k = x_k + sign * lambda_2 * Length``
    (``lambda_2 = r[t]``), projected onto the box, for the points ``x = X[rows[t]]``.
    """
    for t in range(count):
        i = rows[t]
        Y[t] = X[i]
        y = X[i, k] + sign[t] * r[t] * length
        Y[t, k] = min(max(y, lower[k]), upper[k])


@numba.njit(cache=True)
def accept_trials(
    X: np.ndarray, f: np.ndarray, rows: np.ndarray, sign: np.ndarray, count: int, Y: np.ndarray, fy: np.ndarray
) -> int:  # pragma: no cover - compiled
    """A trial that improves ``f`` replaces its point (in place) and ends that point's trials;
    the others stay in ``rows`` and ``sign``, compacted in order. Returns how many still try.
    """
    kept = 0
    for t in range(count):
        i = rows[t]
        if fy[t] < f[i]:
            X[i] = Y[t]
            f[i] = fy[t]
        else:
            rows[kept] = i
            sign[kept] = sign[t]
            kept += 1
    return kept
