"""Compiled kernels of one CMA-ES generation for :mod:`optframe.algorithms.cmaes`: sampling and
repair (Eqs. 38-40), ranking with the bound penalty, the mean, path and covariance updates
(Eqs. 41-47), the eigendecomposition and the coordinate-wise termination tests. Equation numbers
are those of Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772 (2016).

Why compiled: at the default population (10 points at n = 10) a generation in numpy was some 60
array calls of 0.3-2 us each, about 100 us against a few us of arithmetic; that bookkeeping was
most of ``auto``'s overhead on a cheap objective (issue 12's target: 1.5 times the bare call).
These loops are that arithmetic. They are the only implementation; the tests check them against
a numpy transcription of the same equations (``tests/cmaes_reference.py``). The kernels never
call the objective or draw random numbers: the strategy draws ``z ~ N(0, I)`` in Python from the
run's generator and hands the repaired points to the evaluator itself.

Numerics: every sum runs in index order in plain IEEE double arithmetic (no fastmath), so a run
does not depend on the machine's vector width or BLAS. The covariance matrix is updated as a
lower triangle and mirrored, so it stays exactly symmetric.

``cache=True``: the machine code is written beside this file in ``__pycache__`` (or numba's user
cache where that is not writable), so only the first process after an install or a change pays
the compilation. The kernels call only each other, inside this one file, so numba's cache (keyed
on this file) never runs a stale callee.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Eigenvalues of C are clamped to this when rounding (or an active update) leaves C indefinite.
_TINY_EIGENVALUE = 1e-300
#: The floor of ``||C^{-1/2} y||^2`` in Eq. 46 (a zero step would divide by zero).
_TINY_NORM = 1e-300


@numba.njit(cache=True)
def sample(
    Z: np.ndarray,
    BD: np.ndarray,
    sigma: float,
    mean: np.ndarray,
    width: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    Y: np.ndarray,
    X: np.ndarray,
    d2: np.ndarray,
) -> bool:  # pragma: no cover - compiled
    """Eqs. 38-40 in the unit cube and the repair: fills ``Y = Z (BD)^T`` (the steps ``y_k = B D
    z_k``), ``X`` (the projections of ``m + sigma y_k`` onto the cube, mapped to the box) and ``d2``
    (each sample's squared distance to its projection); True when a sample was repaired.
    """
    lam, n = Z.shape
    repaired = False
    for k in range(lam):
        dist = 0.0
        for i in range(n):
            y = 0.0
            for j in range(n):
                y += BD[i, j] * Z[k, j]
            Y[k, i] = y
            z = mean[i] + sigma * y  # Eq. 40, in the cube
            projected = min(max(z, 0.0), 1.0)
            X[k, i] = min(lower[i] + projected * width[i], upper[i])  # min: rounding of lower + 1 * width
            dist += (projected - z) * (projected - z)
        d2[k] = dist
        repaired = repaired or dist > 0.0
    return repaired


@numba.njit(cache=True)
def rank(f: np.ndarray, d2: np.ndarray, sigma: float, repaired: bool) -> np.ndarray:  # pragma: no cover - compiled
    """The samples best first: by ``f`` (stable) when none was repaired, else by ``f + alpha d2``
    with ``alpha`` the generation's spread of finite ``f`` over ``sigma^2`` (a point one step
    outside ranks like the generation's worst), ties broken by the distance ``d2`` (a flat ``f``).
    """
    if not repaired:
        return np.argsort(f, kind="mergesort")
    low, high = math.inf, -math.inf
    for v in f:
        if math.isfinite(v):
            low, high = min(low, v), max(high, v)
    spread = high - low if high >= low else 0.0
    ranked = f + (spread / (sigma * sigma)) * d2
    order = np.argsort(ranked, kind="mergesort")
    _break_ties(order, ranked, d2)
    return order


@numba.njit(cache=True)
def _break_ties(order: np.ndarray, key: np.ndarray, tie: np.ndarray) -> None:  # pragma: no cover - compiled
    """Within each run of equal ``key`` in ``order``, sort by ``tie`` (a stable insertion sort:
    runs are short, and together with the stable sort by ``key`` this is ``lexsort((tie, key))``).
    """
    start, size = 0, order.size
    while start < size:
        end = start + 1
        while end < size and key[order[end]] == key[order[start]]:
            end += 1
        for i in range(start + 1, end):
            item = order[i]
            j = i - 1
            while j >= start and tie[order[j]] > tie[item]:
                order[j + 1] = order[j]
                j -= 1
            order[j + 1] = item
        start = end


@numba.njit(cache=True)
def update_mean_and_paths(  # pragma: no cover - compiled
    Y: np.ndarray,
    order: np.ndarray,
    w: np.ndarray,
    mean: np.ndarray,
    ps: np.ndarray,
    pc: np.ndarray,
    invsqrtC: np.ndarray,
    sigma: float,
    cs: float,
    ps_factor: float,
    cc: float,
    pc_factor: float,
    hsig_norm: float,
    hsig_limit: float,
) -> tuple[float, bool]:
    """Eqs. 41, 43 and 45 in place from the ``mu`` best steps: ``m``, ``p_sigma`` and ``p_c``, whose
    update stalls while ``||p_sigma|| / hsig_norm >= hsig_limit`` (``h_sigma = 0``, Table 1's
    footnote); returns ``(||p_sigma||, h_sigma)``.
    """
    n, mu = mean.size, w.size
    yw = np.zeros(n)
    for r in range(mu):
        row = order[r]
        for i in range(n):
            yw[i] += w[r] * Y[row, i]
    norm2 = 0.0
    for i in range(n):
        mean[i] += sigma * yw[i]  # Eq. 41, c_m = 1
        s = 0.0
        for j in range(n):
            s += invsqrtC[i, j] * yw[j]
        ps[i] = (1 - cs) * ps[i] + ps_factor * s  # Eq. 43
        norm2 += ps[i] * ps[i]
    norm = math.sqrt(norm2)
    hsig = norm / hsig_norm < hsig_limit
    for i in range(n):
        pc[i] = (1 - cc) * pc[i] + (pc_factor * yw[i] if hsig else 0.0)  # Eq. 45
    return norm, hsig


@numba.njit(cache=True)
def update_covariance(
    C: np.ndarray,
    Y: np.ndarray,
    order: np.ndarray,
    mw: np.ndarray,
    pc: np.ndarray,
    invsqrtC: np.ndarray,
    decay: float,
    cmu_n: float,
    w_neg: np.ndarray,
) -> None:  # pragma: no cover
    """Eq. 47 in place: ``C <- decay C + c_1 p_c p_c^T + sum_i c_mu w°_i y_{i:lambda} y_{i:lambda}^T``.

    ``mw`` holds ``c_mu w_i`` for the ``mu`` best steps followed by room for the negative ones;
    with active weights (``w_neg`` not empty) those are ``c_mu w_i n / ||C^{-1/2} y_i||^2``
    (Eq. 46), written into ``mw`` here. ``c_1`` is the last entry of ``mw``.
    """
    n, mu, k = C.shape[0], mw.size - 1 - w_neg.size, mw.size - 1
    for r in range(mu, k):  # Eq. 46
        row = order[r]
        norm2 = 0.0
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += invsqrtC[i, j] * Y[row, j]
            norm2 += s * s
        mw[r] = cmu_n * w_neg[r - mu] / max(norm2, _TINY_NORM)
    c1 = mw[k]
    for i in range(n):
        for j in range(i + 1):
            s = c1 * pc[i] * pc[j]
            for r in range(k):
                row = order[r]
                s += mw[r] * Y[row, i] * Y[row, j]
            C[i, j] = decay * C[i, j] + s
            C[j, i] = C[i, j]


@numba.njit(cache=True)
def decompose(C: np.ndarray, BD: np.ndarray, invsqrtC: np.ndarray) -> tuple[float, float]:  # pragma: no cover
    """``C = B D^2 B^T``: fills ``BD = B diag(D)`` (Eq. 39) and ``invsqrtC = B D^{-1} B^T`` (Eq. 43);
    returns ``(max D, condition of C)``. An indefinite C (rounding, or an active update between
    decompositions) has its eigenvalues clamped and is rebuilt, so C stays the matrix sampled from.
    """
    eig, B = np.linalg.eigh(C)
    n = eig.size
    if eig[0] <= 0.0:
        eig = np.maximum(eig, _TINY_EIGENVALUE)
        for i in range(n):
            for j in range(n):
                s = 0.0
                for r in range(n):
                    s += B[i, r] * eig[r] * B[j, r]
                C[i, j] = s
    D = np.sqrt(eig)
    for i in range(n):
        for j in range(n):
            BD[i, j] = B[i, j] * D[j]
            s = 0.0
            for r in range(n):
                s += B[i, r] * B[j, r] / D[r]
            invsqrtC[i, j] = s
    return math.sqrt(eig[n - 1]), eig[n - 1] / eig[0]  # eigh sorts ascending


@numba.njit(cache=True)
def coordinate_tests(
    mean: np.ndarray, sigma: float, C: np.ndarray, pc: np.ndarray, BD: np.ndarray, axis: int, tolx: float
) -> tuple[bool, int]:  # pragma: no cover - compiled
    """The tutorial's B.3 tests on coordinates: ``(tolx, no_effect)``. ``tolx``: ``sigma sqrt(C_ii)``
    and ``sigma |p_c,i|`` below ``tolx`` for every i. ``no_effect``: 1 when a tenth of ``sigma``
    along principal axis ``axis`` leaves the mean unchanged (``noeffectaxis``), 2 when a fifth of a
    coordinate's standard deviation leaves a coordinate unchanged (``noeffectcoord``), else 0.
    """
    n = mean.size
    small, axis_moves, coord_stuck = True, False, False
    for i in range(n):
        sd = sigma * math.sqrt(max(C[i, i], 0.0))  # C may be indefinite until decomposed
        small = small and sd < tolx and sigma * abs(pc[i]) < tolx
        m = mean[i]
        axis_moves = axis_moves or m != m + 0.1 * sigma * BD[i, axis]
        coord_stuck = coord_stuck or m == m + 0.2 * sd
    if not axis_moves:
        return small, 1
    return small, 2 if coord_stuck else 0
