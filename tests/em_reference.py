"""A small, readable numpy transcription of EM's Eqs. 6-8 (Yin, Wang & Wei 2011, Sec. 2), the
reference the compiled kernels (optframe.algorithms._em_kernels) are tested against, and the
numpy baseline of the EM speed benchmark. Written for clarity, not speed."""

from __future__ import annotations

import numpy as np

TINY = np.finfo(float).tiny


def charges(f: np.ndarray, n: int) -> np.ndarray:
    """Eq. 6: q_i = exp(-n (f_i - f_best) / sum_k (f_k - f_best)); +inf values get 0, and all
    charges are 1 when every (finite) value equals the best."""
    f = np.asarray(f, dtype=float)
    best = f.min()
    if best == np.inf:
        return np.ones_like(f)
    finite = np.isfinite(f)
    spread = (f[finite] - best).sum()
    if spread <= 0:
        return finite.astype(float)
    with np.errstate(invalid="ignore"):
        return np.where(finite, np.exp(-n * ((f - best) / spread)), 0.0)


def total_force(X: np.ndarray, f: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Eq. 7: F_i = sum_{j != i} s_ij (x_j - x_i) q_i q_j / ||x_j - x_i||^2, s_ij = +1 if
    f_j < f_i (attraction) else -1; the squared distance is clamped to the smallest normal
    double, so coincident points (and i = j) add a finite weight times a zero difference."""
    D = X[None, :, :] - X[:, None, :]  # D[i, j] = x_j - x_i
    d2 = np.maximum((D**2).sum(axis=2), TINY)
    s = np.where(f[None, :] < f[:, None], 1.0, -1.0)
    W = s * q[:, None] * q[None, :] / d2
    np.fill_diagonal(W, 0.0)
    return (W[:, :, None] * D).sum(axis=1)


def move(X: np.ndarray, F: np.ndarray, lam: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Eq. 8: every row but row 0 (the best) moves to x + lam F/||F|| R_NG, R_NG the room left
    towards the upper bound where F_k > 0 and towards the lower bound otherwise; a row with
    F = 0 stays. The result is clipped to the box (only rounding can leave it)."""
    Y = X.copy()
    for i in range(1, len(X)):
        norm = np.linalg.norm(F[i])
        if norm == 0:
            continue
        u = F[i] / norm
        room = np.where(u > 0, upper - X[i], X[i] - lower)
        Y[i] = np.clip(X[i] + lam[i] * u * room, lower, upper)
    return Y


def step(X: np.ndarray, f: np.ndarray, lam: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Eqs. 6-8 together: the new population (row 0 unchanged)."""
    return move(X, total_force(X, f, charges(f, X.shape[1])), lam, lower, upper)


def local_search(
    evaluator, X: np.ndarray, f: np.ndarray, rng: np.random.Generator, length: float, lsiter: int, all_points: bool
) -> None:
    """Birbil & Fang's Local(LSITER, delta) as EM runs it, in place: per coordinate one random
    direction per point, then up to lsiter trials x_k +- lambda_2 length (projected onto the
    box); a point's first improvement replaces it and ends its trials. The points still trying
    are evaluated as one batch per trial, in row order."""
    rows = np.arange(len(X)) if all_points else np.array([int(f.argmin())])
    for k in range(X.shape[1]):
        sign = np.where(rng.random(rows.size) > 0.5, 1.0, -1.0)
        active = np.ones(rows.size, dtype=bool)
        for _ in range(lsiter):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            Y = X[rows[idx]]
            Y[:, k] += sign[idx] * rng.random(idx.size) * length
            Y = np.clip(Y, evaluator.lower, evaluator.upper)
            fy = evaluator.batch(Y)
            better = fy < f[rows[idx]]
            X[rows[idx[better]]] = Y[better]
            f[rows[idx[better]]] = fy[better]
            active[idx[better]] = False
