"""The kinematics kernels of the compiled IK engine (see :mod:`.engine`): the random stream,
the arm in the kernels' form, forward kinematics, the geometric Jacobian and the pose errors, as
numba kernels (``@njit(cache=True)``), tested against the numpy reference of :class:`~.arm.Arm`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from .arm import Arm


# ------------------------------------------------------------------------ random numbers
@njit(cache=True, inline="always")
def _next(state: np.ndarray) -> float:
    """A uniform double in [0, 1) from the splitmix64 stream ``state[0]`` (Steele et al. 2014)."""
    state[0] += np.uint64(0x9E3779B97F4A7C15)
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# ------------------------------------------------------------------------ kinematics
@njit(cache=True, inline="always")
def _chain(K, q, T, Z, P, want_axes):
    """FK of one configuration: the tool pose into ``T[0]`` and, with ``want_axes``, each
    joint's world axis ``Z (n, 3)`` and a point on it ``P (n, 3)``.

    ``K = (A, rev)``: the chain ``A_0 J_1(q_1) A_1 ... J_n(q_n) A_n`` with each motion ``J_i``
    about or along the local z axis (see :func:`chain_arrays`), so a revolute joint mixes two
    columns of the running frame (``F Rz``) and a prismatic one moves its origin along the third
    (``F Tz``); only the constant ``A_i`` are full (3x4) products. The frame lives in 12 locals
    (allocation-free: this is the hot loop). ``T`` is ``(3, 4, 4)``: the pose in ``T[0]``, the
    rest scratch for the callers.
    """
    A, rev = K
    n = q.shape[0]
    r00, r01, r02, t0 = A[0, 0, 0], A[0, 0, 1], A[0, 0, 2], A[0, 0, 3]
    r10, r11, r12, t1 = A[0, 1, 0], A[0, 1, 1], A[0, 1, 2], A[0, 1, 3]
    r20, r21, r22, t2 = A[0, 2, 0], A[0, 2, 1], A[0, 2, 2], A[0, 2, 3]
    for i in range(n):
        if want_axes:  # the joint's axis is the frame's z column, through its origin
            Z[i, 0], Z[i, 1], Z[i, 2] = r02, r12, r22
            P[i, 0], P[i, 1], P[i, 2] = t0, t1, t2
        if rev[i]:
            c, s = math.cos(q[i]), math.sin(q[i])
            r00, r01 = c * r00 + s * r01, c * r01 - s * r00
            r10, r11 = c * r10 + s * r11, c * r11 - s * r10
            r20, r21 = c * r20 + s * r21, c * r21 - s * r20
        else:
            d = q[i]
            t0, t1, t2 = t0 + d * r02, t1 + d * r12, t2 + d * r22
        L = A[i + 1]
        a00, a01, a02, a03 = L[0, 0], L[0, 1], L[0, 2], L[0, 3]
        a10, a11, a12, a13 = L[1, 0], L[1, 1], L[1, 2], L[1, 3]
        a20, a21, a22, a23 = L[2, 0], L[2, 1], L[2, 2], L[2, 3]
        t0 += r00 * a03 + r01 * a13 + r02 * a23
        t1 += r10 * a03 + r11 * a13 + r12 * a23
        t2 += r20 * a03 + r21 * a13 + r22 * a23
        r00, r01, r02 = (
            r00 * a00 + r01 * a10 + r02 * a20,
            r00 * a01 + r01 * a11 + r02 * a21,
            r00 * a02 + r01 * a12 + r02 * a22,
        )
        r10, r11, r12 = (
            r10 * a00 + r11 * a10 + r12 * a20,
            r10 * a01 + r11 * a11 + r12 * a21,
            r10 * a02 + r11 * a12 + r12 * a22,
        )
        r20, r21, r22 = (
            r20 * a00 + r21 * a10 + r22 * a20,
            r20 * a01 + r21 * a11 + r22 * a21,
            r20 * a02 + r21 * a12 + r22 * a22,
        )
    out = T[0]
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = r00, r01, r02, t0
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = r10, r11, r12, t1
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = r20, r21, r22, t2
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


def _z_frame(u: np.ndarray) -> np.ndarray:
    """A rotation ``G`` with ``G e_z = u`` (the identity for ``u = e_z``, so a DH chain keeps
    its own matrices).
    """
    if np.array_equal(u, [0.0, 0.0, 1.0]):
        return np.eye(3)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def chain_arrays(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' form of ``arm``: ``(A (n + 1, 3, 4), revolute (n,))`` with the chain
    ``base F_1 M_1(q_1) F_2 ... M_n(q_n) F_{n+1} tool`` (serial_chain.py) rewritten as
    ``A_0 J_1(q_1) A_1 ... J_n(q_n) A_n``, each motion about or along z.

    ``M_i(q) = G_i J_i(q + offset_i) G_i^T`` with ``G_i e_z = u_i``, and ``J(q + o) = J(o) J(q)``,
    so ``A_{i-1}`` absorbs ``G_i`` and the offset's motion, ``A_i`` starts with ``G_i^T``.
    """
    ch, n = arm.chain, arm.n
    assert ch.offset is not None  # (filled in by SerialChain.__post_init__)
    A = np.empty((n + 1, 4, 4))
    left = np.array(arm.base, dtype=float)  # what precedes F_i in the current constant product
    for i in range(n):
        G = np.eye(4)
        G[:3, :3] = _z_frame(np.asarray(ch.axis[i], dtype=float))
        J = np.eye(4)
        o = float(ch.offset[i])
        if arm.revolute[i]:
            J[:2, :2] = [[math.cos(o), -math.sin(o)], [math.sin(o), math.cos(o)]]
        else:
            J[2, 3] = o
        A[i] = left @ ch.fixed[i] @ G @ J
        left = G.T
    A[n] = left @ ch.fixed[n] @ arm.tool
    return np.ascontiguousarray(A[:, :3, :]), np.array(arm.revolute, dtype=np.bool_)


@njit(cache=True, inline="always")
def _jacobian(rev, T, Z, P, J, sw):
    """Geometric Jacobian ``(6, n)``: revolute ``[z x (p - p_i); sw z]``, prismatic ``[z; 0]``
    (``sw``: the weight of the orientation rows).
    """
    n = Z.shape[0]
    for i in range(n):
        if rev[i]:
            rx, ry, rz = T[0, 3] - P[i, 0], T[1, 3] - P[i, 1], T[2, 3] - P[i, 2]
            J[0, i] = Z[i, 1] * rz - Z[i, 2] * ry
            J[1, i] = Z[i, 2] * rx - Z[i, 0] * rz
            J[2, i] = Z[i, 0] * ry - Z[i, 1] * rx
            J[3, i], J[4, i], J[5, i] = Z[i, 0] * sw, Z[i, 1] * sw, Z[i, 2] * sw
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
        _jacobian(K[1], T[0], Z, P, out[j], 1.0)
    return out


# ------------------------------------------------------------------------ pose error
@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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
