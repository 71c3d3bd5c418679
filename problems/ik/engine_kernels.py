"""The kinematics kernels of the compiled IK engine (see :mod:`.engine`): the random stream,
forward kinematics, the geometric Jacobian and the pose errors, as numba kernels
(``@njit(cache=True)``), tested against the numpy reference of :class:`~.arm.Arm`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# ------------------------------------------------------------------------ random numbers
@njit(cache=True)
def _next(state: np.ndarray) -> float:
    """A uniform double in [0, 1) from the splitmix64 stream ``state[0]`` (Steele et al. 2014)."""
    state[0] += np.uint64(0x9E3779B97F4A7C15)
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# ------------------------------------------------------------------------ kinematics
@njit(cache=True)
def _chain(K, q, T, Z, P, want_axes):
    """FK of one configuration: the tool pose into ``T (4, 4)`` and, with ``want_axes``, each
    joint's world axis ``Z (n, 3)`` and a point on it ``P (n, 3)``.

    ``T`` must hold 16 more entries of scratch after the pose: it is ``(3, 4, 4)``, the pose
    in ``T[0]`` (allocation-free: this is the hot loop).
    """
    W0, Mc, Ms, M1, Md, end, theta0, d0, rev, u, shift = K
    n = q.shape[0]
    F, L = T[1], T[2]
    F[:, :] = W0
    for i in range(n):
        if want_axes and shift == 0:
            _axis(F, u, i, Z, P)
        if rev[i]:
            th = q[i] + theta0[i]
            c, s = math.cos(th), math.sin(th)
            for a in range(3):  # rigid: the last row is 0 0 0 1
                for b in range(4):
                    L[a, b] = c * Mc[i, a, b] + s * Ms[i, a, b] + M1[i, a, b]
        else:
            dist = q[i] + d0[i]
            for a in range(3):
                for b in range(4):
                    L[a, b] = dist * Md[i, a, b] + M1[i, a, b]
        _mul_inplace(F, L)
        if want_axes and shift == 1:
            _axis(F, u, i, Z, P)
    out = T[0]
    for a in range(3):
        for b in range(4):
            out[a, b] = F[a, 0] * end[0, b] + F[a, 1] * end[1, b] + F[a, 2] * end[2, b]
        out[a, 3] += F[a, 3]
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _mul_inplace(F, L):
    """``F <- F L`` for rigid transforms (rows 0-2; the last rows stay 0 0 0 1)."""
    for a in range(3):
        f0, f1, f2, f3 = F[a, 0], F[a, 1], F[a, 2], F[a, 3]
        for b in range(4):
            F[a, b] = f0 * L[0, b] + f1 * L[1, b] + f2 * L[2, b]
        F[a, 3] += f3


@njit(cache=True)
def _axis(F, u, i, Z, P):
    for a in range(3):
        Z[i, a] = F[a, 0] * u[i, 0] + F[a, 1] * u[i, 1] + F[a, 2] * u[i, 2]
        P[i, a] = F[a, 3]


@njit(cache=True)
def _jacobian(rev, T, Z, P, J):
    """Geometric Jacobian ``(6, n)``: revolute ``[z x (p - p_i); z]``, prismatic ``[z; 0]``."""
    n = Z.shape[0]
    for i in range(n):
        if rev[i]:
            rx, ry, rz = T[0, 3] - P[i, 0], T[1, 3] - P[i, 1], T[2, 3] - P[i, 2]
            J[0, i] = Z[i, 1] * rz - Z[i, 2] * ry
            J[1, i] = Z[i, 2] * rx - Z[i, 0] * rz
            J[2, i] = Z[i, 0] * ry - Z[i, 1] * rx
            J[3, i], J[4, i], J[5, i] = Z[i, 0], Z[i, 1], Z[i, 2]
        else:
            J[0, i], J[1, i], J[2, i] = Z[i, 0], Z[i, 1], Z[i, 2]
            J[3, i] = J[4, i] = J[5, i] = 0.0


@njit(cache=True)
def fk_many(K, Q):
    """Tool poses ``(k, 4, 4)`` of configurations ``Q (k, n)`` (the kernel FK, for tests)."""
    k, n = Q.shape
    out = np.empty((k, 4, 4))
    Z, P, T = np.empty((n, 3)), np.empty((n, 3)), np.zeros((3, 4, 4))
    for j in range(k):
        _chain(K, Q[j], T, Z, P, False)
        out[j] = T[0]
    return out


@njit(cache=True)
def jacobian_many(K, Q):
    """Geometric Jacobians ``(k, 6, n)`` of configurations ``Q (k, n)`` (for tests)."""
    k, n = Q.shape
    out = np.empty((k, 6, n))
    Z, P, T = np.empty((n, 3)), np.empty((n, 3)), np.zeros((3, 4, 4))
    for j in range(k):
        _chain(K, Q[j], T, Z, P, True)
        _jacobian(K[8], T[0], Z, P, out[j])
    return out


# ------------------------------------------------------------------------ pose error
@njit(cache=True)
def _pose_error(TS, Td, sw, e):
    """``e = [P_d - p; sw log(R_d R^T)]`` into ``e (6,)``; returns ``(|P_d - p|, angle)``.

    ``l = vee(A - A^T)`` with ``A = R_d R^T`` is ``2 sin(phi) a`` and ``tr A - 1 = 2 cos phi``;
    near ``phi = pi``, where ``l`` loses the axis, it comes from the symmetric part of ``A``.
    """
    A = TS[1]  # scratch (see _chain)
    T = TS[0]
    for a in range(3):
        for b in range(3):
            A[a, b] = Td[a, 0] * T[b, 0] + Td[a, 1] * T[b, 1] + Td[a, 2] * T[b, 2]
    lx, ly, lz = A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]
    c2 = A[0, 0] + A[1, 1] + A[2, 2] - 1.0
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    angle = math.atan2(ln, c2)
    if ln > 1e-6 or c2 > 0.0:
        scale = angle / ln if ln > 1e-300 else 0.5
        e[3], e[4], e[5] = sw * scale * lx, sw * scale * ly, sw * scale * lz
    else:  # phi near pi: A + A^T = 2 cos phi I + 2 (1 - cos phi) a a^T
        j = 0
        for a in range(1, 3):
            if A[a, a] > A[j, j]:
                j = a
        ax = A[3]
        for a in range(3):
            ax[a] = 0.5 * (A[a, j] + A[j, a])
        ax[j] = A[j, j] - 0.5 * c2
        nrm = math.sqrt(ax[0] ** 2 + ax[1] ** 2 + ax[2] ** 2)
        sign = 1.0 if ax[0] * lx + ax[1] * ly + ax[2] * lz >= 0.0 else -1.0
        for a in range(3):
            e[3 + a] = sw * sign * angle * ax[a] / nrm
    pos2 = 0.0
    for a in range(3):
        e[a] = Td[a, 3] - T[a, 3]
        pos2 += e[a] * e[a]
    return math.sqrt(pos2), angle


@njit(cache=True)
def _screen_error(K, q, Td, w, TS, Z, P):
    """A Jacobian-free ranking error ``|P_d - p|^2 + w (2 - (tr(R_d^T R) - 1))``, increasing
    with the angle like ``w phi^2``.
    """
    _chain(K, q, TS, Z, P, False)
    T = TS[0]
    d2, tr = 0.0, 0.0
    for a in range(3):
        d = Td[a, 3] - T[a, 3]
        d2 += d * d
        for b in range(3):
            tr += Td[a, b] * T[a, b]
    return d2 + w * (3.0 - tr)
