"""A numpy transcription of one CMA-ES generation (Hansen's tutorial, arXiv:1604.00772, Eqs.
38-47), the readable reference the compiled kernels of ``algorithms/_cmaes_kernels.py`` are
tested against. Each function has its kernel's name and arguments and works on copies."""

from __future__ import annotations

import math

import numpy as np


def sample(Z, BD, sigma, mean, width, lower, upper):
    """Eqs. 38-40 and the repair by projection: ``(Y, X, d2, repaired)``."""
    Y = Z @ BD.T
    Zc = mean + sigma * Y
    Zp = np.clip(Zc, 0.0, 1.0)
    X = np.minimum(lower + Zp * width, upper)
    d2 = np.sum((Zp - Zc) ** 2, axis=1)
    return Y, X, d2, bool(d2.any())


def rank(f, d2, sigma, repaired):
    """By f (stable) without a repair, else by f + spread / sigma^2 d2, ties by d2."""
    if not repaired:
        return np.argsort(f, kind="stable")
    finite = f[np.isfinite(f)]
    spread = float(finite.max() - finite.min()) if finite.size else 0.0
    ranked = f + (spread / sigma**2) * d2
    return np.lexsort((d2, ranked))


def update_mean_and_paths(
    Y, order, w, mean, ps, pc, invsqrtC, sigma, cs, ps_factor, cc, pc_factor, hsig_norm, hsig_limit
):
    """Eqs. 41, 43, 45: ``(mean, ps, pc, ||ps||, h_sigma)``."""
    yw = w @ Y[order[: w.size]]
    mean = mean + sigma * yw
    ps = (1 - cs) * ps + ps_factor * (invsqrtC @ yw)
    norm = float(np.linalg.norm(ps))
    hsig = norm / hsig_norm < hsig_limit
    pc = (1 - cc) * pc + (pc_factor * yw if hsig else 0.0)
    return mean, ps, pc, norm, hsig


def update_covariance(C, Y, order, mw, pc, invsqrtC, decay, cmu_n, w_neg):
    """Eq. 47 (with Eq. 46's scaled negative weights when ``w_neg`` is not empty): the new C."""
    k = mw.size - 1
    mu = k - w_neg.size
    weights = mw[:k].copy()
    steps = Y[order[:k]]
    if w_neg.size:
        V = steps[mu:] @ invsqrtC.T
        weights[mu:] = cmu_n * w_neg / np.maximum(np.sum(V * V, axis=1), 1e-300)
    return decay * C + mw[k] * np.outer(pc, pc) + (steps * weights[:, None]).T @ steps


def decompose(C):
    """``C = B D^2 B^T`` with clamped eigenvalues: ``(C, B diag(D), C^{-1/2}, max D, condition)``."""
    eig, B = np.linalg.eigh(C)
    if eig[0] <= 0:
        eig = np.maximum(eig, 1e-300)
        C = (B * eig) @ B.T
    D = np.sqrt(eig)
    return C, B * D, (B / D) @ B.T, math.sqrt(eig[-1]), eig[-1] / eig[0]


def coordinate_tests(mean, sigma, C, pc, BD, axis, tolx):
    """``(tolx, no_effect)`` as the kernel: 1 noeffectaxis, 2 noeffectcoord, 0 neither."""
    sd = sigma * np.sqrt(np.maximum(np.diagonal(C), 0.0))
    small = bool(sd.max() < tolx and sigma * np.abs(pc).max() < tolx)
    if np.all(mean == mean + 0.1 * sigma * BD[:, axis]):
        return small, 1
    return small, 2 if np.any(mean == mean + 0.2 * sd) else 0
