"""One start of the compiled IK engine (see :mod:`.engine`): the option vector layout, the
scratch of a solve, the residual and Jacobian at a point, the damped least-squares step
(Cholesky), the projection onto the limits, and the Levenberg-Marquardt iterations with their
polish (``@njit(cache=True)``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .engine_kernels import _chain, _jacobian, _pose_error

#: An accepted step that lowers E by less than this fraction of it counts as a stall.
STATIONARY = 1e-10

# Option vector layout (floats; the counts are whole numbers stored as floats).
(
    O_TOL_POS,
    O_TOL_ROT,
    O_W,
    O_LAM0,
    O_LAM_DOWN,
    O_LAM_UP,
    O_FLOOR,
    O_MU_MAX,
    O_MAX_ITER,
    O_SCREEN,
    O_KEEP,
    O_MAX_STARTS,
    O_POLISH_POS,
    O_POLISH_ROT,
    O_FAIL_REPEAT,
    O_FAIL_RTOL,
    O_ALL,
    O_PATIENCE,
    O_MAX_SOL,
    O_DEADLINE,
    O_POLISH_ITER,
) = range(21)
N_OPTIONS = 21


# ------------------------------------------------------------------------ scratch
@njit(cache=True)
def _workspace(n, group):
    """The scratch of one solve, views of one allocation (the hot loops allocate nothing):
    ``(work, q0, cand, score, q, err)`` with ``work = (T, Z, P, J, e, H, g, dq, qt, Jt, et,
    err_t)`` for the iterations (see :func:`_lm`), ``q0`` the converged point kept during its
    polish, ``cand (group, n)`` and ``score`` a group of candidate starts, ``q`` the start and
    ``err`` its errors.
    """
    buf = np.zeros(64 + n * (23 + n) + group * (n + 1))
    T = buf[:48].reshape((3, 4, 4))
    o = 48
    Z = buf[o : o + 3 * n].reshape((n, 3))
    P = buf[o + 3 * n : o + 6 * n].reshape((n, 3))
    J = buf[o + 6 * n : o + 12 * n].reshape((6, n))
    Jt = buf[o + 12 * n : o + 18 * n].reshape((6, n))
    o += 18 * n
    H = buf[o : o + n * n].reshape((n, n))
    o += n * n
    g, dq, qt, q0, q = (
        buf[o : o + n],
        buf[o + n : o + 2 * n],
        buf[o + 2 * n : o + 3 * n],
        buf[o + 3 * n : o + 4 * n],
        buf[o + 4 * n : o + 5 * n],
    )
    o += 5 * n
    e, et, err_t, err = buf[o : o + 6], buf[o + 6 : o + 12], buf[o + 12 : o + 14], buf[o + 14 : o + 16]
    o += 16
    cand = buf[o : o + group * n].reshape((group, n))
    score = buf[o + group * n : o + group * (n + 1)]
    return (T, Z, P, J, e, H, g, dq, qt, Jt, et, err_t), q0, cand, score, q, err


# ------------------------------------------------------------------------ one start
@njit(cache=True, inline="always")
def _evaluate(K, q, Td, sw, T, Z, P, J, e, out2):
    """Residual, ``E``, errors and weighted Jacobian at ``q``; returns ``E``."""
    _chain(K, q, T, Z, P, True)
    _jacobian(K[1], T[0], Z, P, J, sw)
    pos, ang = _pose_error(T, Td, sw, e)
    out2[0], out2[1] = pos, ang
    return e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3] + e[4] * e[4] + e[5] * e[5]


@njit(cache=True, inline="always")
def _step(J, e, mu, H, g, dq):
    """``dq`` solving ``(J^T J + mu I) dq = J^T e``; False if not positive definite."""
    n = J.shape[1]
    e0, e1, e2, e3, e4, e5 = e[0], e[1], e[2], e[3], e[4], e[5]
    for i in range(n):  # the lower triangle of J^T J (+ mu on the diagonal), and J^T e
        j0, j1, j2, j3, j4, j5 = J[0, i], J[1, i], J[2, i], J[3, i], J[4, i], J[5, i]
        g[i] = j0 * e0 + j1 * e1 + j2 * e2 + j3 * e3 + j4 * e4 + j5 * e5
        for j in range(i):
            H[i, j] = j0 * J[0, j] + j1 * J[1, j] + j2 * J[2, j] + j3 * J[3, j] + j4 * J[4, j] + j5 * J[5, j]
        H[i, i] = j0 * j0 + j1 * j1 + j2 * j2 + j3 * j3 + j4 * j4 + j5 * j5 + mu
    return _cholesky_solve(H, g, dq)


@njit(cache=True, inline="always")
def _cholesky_solve(H, g, dq):
    """``dq = H^{-1} g`` by Cholesky, in place (the strict lower triangle of ``H`` becomes the
    factor's, the diagonal its reciprocal: the solves multiply, as a chain of divisions is
    what a small factorisation waits on); False if ``H`` is not positive definite.
    """
    n = g.shape[0]
    for i in range(n):
        for j in range(i):
            s = H[i, j]
            for m in range(j):
                s -= H[i, m] * H[j, m]
            H[i, j] = s * H[j, j]
        s = H[i, i]
        for m in range(i):
            s -= H[i, m] * H[i, m]
        if s <= 0.0:
            return False
        H[i, i] = 1.0 / math.sqrt(s)
    for i in range(n):
        s = g[i]
        for m in range(i):
            s -= H[i, m] * dq[m]
        dq[i] = s * H[i, i]
    for i in range(n - 1, -1, -1):
        s = dq[i]
        for m in range(i + 1, n):
            s -= H[m, i] * dq[m]
        dq[i] = s * H[i, i]
    return True


@njit(cache=True, inline="always")
def _project(q, lim):
    """Onto the joint limits ``lim[0:2]``, periodic joints (``lim[2]``) wrapped to ``[-pi, pi)``."""
    lower, upper, periodic = lim[0], lim[1], lim[2]
    for i in range(q.shape[0]):
        if periodic[i] != 0.0:
            q[i] = ((q[i] + math.pi) % (2.0 * math.pi)) - math.pi
        elif q[i] < lower[i]:
            q[i] = lower[i]
        elif q[i] > upper[i]:
            q[i] = upper[i]


@njit(cache=True)
def _descend(K, lim, opt, Td, q, err, work, q0, tol_pos, tol_rot, max_iter):
    """Damped least squares from ``q`` (changed in place) until both errors are within
    ``tol_pos``/``tol_rot``, a stall or ``max_iter`` iterations; a converged start then goes
    on to the polish tolerances (at most ``O_POLISH_ITER`` more iterations, no further once a
    step fails to lower ``E``), keeping the point with the lower errors (``q0``: scratch).

    Returns ``(status, E, iterations)``: 0 converged, 1 stalled, 2 out of iterations; ``err``
    holds the position and angle errors at ``q``.
    """
    status, E, it = _lm(K, lim, opt, Td, q, err, work, tol_pos, tol_rot, max_iter)
    if status != 0:
        return status, E, it
    ppos, prot = opt[O_POLISH_POS], opt[O_POLISH_ROT]
    if err[0] <= ppos and err[1] <= prot:
        return 0, E, it
    q0[:] = q
    e0, e1 = err[0], err[1]
    _, E1, k = _lm(K, lim, opt, Td, q, err, work, ppos, prot, int(opt[O_POLISH_ITER]), True, True)
    if max(err[0] / ppos, err[1] / prot) > max(e0 / ppos, e1 / prot) or err[0] > tol_pos or err[1] > tol_rot:
        q[:] = q0  # (E fell, but the errors did not: keep the converged point)
        err[0], err[1] = e0, e1
    else:
        E = E1
    return 0, E, it + k


@njit(cache=True)
def _held_step(J, Jt, e, mu, H, g, dq, q, qt, lim):
    """The polish's active set: a joint the step ``qt = q + dq`` pushes through its limit is
    held there (its column of ``Jt`` zeroed) and the step re-solved without it, since clipping
    the full step is no descent for a solution pinned at a limit.
    """
    lower, upper, periodic = lim[0], lim[1], lim[2]
    n = q.shape[0]
    held = False
    for i in range(n):
        out = periodic[i] == 0.0 and (qt[i] < lower[i] or qt[i] > upper[i])
        held = held or out
        for a in range(6):
            Jt[a, i] = 0.0 if out else J[a, i]  # (Jt is scratch until the trial point is evaluated)
    if held and _step(Jt, e, mu, H, g, dq):
        for i in range(n):
            qt[i] = q[i] + dq[i]


@njit(cache=True)
def _lm(K, lim, opt, Td, q, err, work, tol_pos, tol_rot, max_iter, evaluated=False, active_set=False):
    """The damped least-squares iterations of :func:`_descend` (``evaluated``: ``work`` already
    holds the residual and Jacobian at ``q``; ``active_set``: the polish's :func:`_held_step`).

    The current and trial point's Jacobian and residual swap buffers on an accepted step; on
    return ``work``'s ``J`` and ``e`` hold those of ``q``.
    """
    T, Z, P, J, e, H, g, dq, qt, Jt, et, err_t = work
    Jw, ew = J, e
    sw = math.sqrt(opt[O_W])
    lam, lam_down, lam_up = opt[O_LAM0], opt[O_LAM_DOWN], opt[O_LAM_UP]
    floor, mu_max = opt[O_FLOOR], opt[O_MU_MAX]
    n = q.shape[0]
    if evaluated:
        E, it = e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3] + e[4] * e[4] + e[5] * e[5], 0
    else:
        E, it = _evaluate(K, q, Td, sw, T, Z, P, J, e, err), 1
    swapped, status = False, -1
    while status < 0:
        mu = lam * (E + floor)
        if err[0] <= tol_pos and err[1] <= tol_rot:
            status = 0
        elif it >= max_iter:
            status = 2
        elif mu > mu_max or not _step(J, e, mu, H, g, dq):
            status = 1
        if status >= 0:
            break
        for i in range(n):
            qt[i] = q[i] + dq[i]
        if active_set:
            _held_step(J, Jt, e, mu, H, g, dq, q, qt, lim)
        _project(qt, lim)
        Et = _evaluate(K, qt, Td, sw, T, Z, P, Jt, et, err_t)
        it += 1
        if Et < E:
            stationary = E - Et <= STATIONARY * E
            for i in range(n):
                q[i] = qt[i]
            J, Jt, e, et, swapped = Jt, J, et, e, not swapped
            err[0], err[1], E = err_t[0], err_t[1], Et
            lam *= lam_down
            if stationary and not (err[0] <= tol_pos and err[1] <= tol_rot):
                status = 1
        else:
            lam *= lam_up
    if swapped:
        Jw[:, :] = J
        ew[:] = e
    return status, E, it
