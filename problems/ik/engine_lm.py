"""One start of the compiled IK engine (see :mod:`.engine`): the option vector layout, the
residual and Jacobian at a point, the damped least-squares step (Cholesky), the projection onto
the limits, and the Levenberg-Marquardt iterations with their polish (``@njit(cache=True)``).
"""

from __future__ import annotations

import math

from numba import njit

from .engine_kernels import _chain, _jacobian, _pose_error

#: An accepted step that lowers E by less than this fraction of it counts as a stall.
STATIONARY = 1e-10

# Option vector layout (floats; the counts are whole numbers stored as floats).
(O_TOL_POS, O_TOL_ROT, O_W, O_LAM0, O_LAM_DOWN, O_LAM_UP, O_FLOOR, O_MU_MAX, O_MAX_ITER, O_SCREEN, O_KEEP,
 O_MAX_STARTS, O_POLISH_POS, O_POLISH_ROT, O_FAIL_REPEAT, O_FAIL_RTOL, O_ALL, O_PATIENCE, O_MAX_SOL,
 O_DEADLINE, O_POLISH_ITER) = range(21)
N_OPTIONS = 21


# ------------------------------------------------------------------------ one start
@njit(cache=True)
def _evaluate(K, q, Td, sw, T, Z, P, J, e, out2):
    """Residual, ``E``, errors and weighted Jacobian at ``q``; returns ``E``."""
    _chain(K, q, T, Z, P, True)
    _jacobian(K[8], T[0], Z, P, J)
    for a in range(3, 6):
        for i in range(J.shape[1]):
            J[a, i] *= sw
    pos, ang = _pose_error(T, Td, sw, e)
    out2[0], out2[1] = pos, ang
    E = 0.0
    for a in range(6):
        E += e[a] * e[a]
    return E


@njit(cache=True)
def _step(J, e, mu, H, g, dq):
    """``dq`` solving ``(J^T J + mu I) dq = J^T e`` by Cholesky; False if not positive definite."""
    n = J.shape[1]
    for i in range(n):
        s = 0.0
        for a in range(6):
            s += J[a, i] * e[a]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for a in range(6):
                s += J[a, i] * J[a, j]
            H[i, j] = s
        H[i, i] += mu
    for i in range(n):  # in place: the lower triangle becomes the Cholesky factor
        for j in range(i + 1):
            s = H[i, j]
            for m in range(j):
                s -= H[i, m] * H[j, m]
            if i == j:
                if s <= 0.0:
                    return False
                H[i, i] = math.sqrt(s)
            else:
                H[i, j] = s / H[j, j]
    for i in range(n):
        s = g[i]
        for m in range(i):
            s -= H[i, m] * dq[m]
        dq[i] = s / H[i, i]
    for i in range(n - 1, -1, -1):
        s = dq[i]
        for m in range(i + 1, n):
            s -= H[m, i] * dq[m]
        dq[i] = s / H[i, i]
    return True


@njit(cache=True)
def _project(q, lower, upper, periodic):
    for i in range(q.shape[0]):
        if periodic[i]:
            q[i] = ((q[i] + math.pi) % (2.0 * math.pi)) - math.pi
        elif q[i] < lower[i]:
            q[i] = lower[i]
        elif q[i] > upper[i]:
            q[i] = upper[i]


@njit(cache=True)
def _descend(K, lim, opt, Td, q, err, work, tol_pos, tol_rot, max_iter):
    """Damped least squares from ``q`` (changed in place) until both errors are within
    ``tol_pos``/``tol_rot``, a stall or ``max_iter`` iterations; a converged start then goes
    on to the polish tolerances (at most ``O_POLISH_ITER`` more iterations, no further once a
    step fails to lower ``E``), keeping the point with the lower errors.

    Returns ``(status, E, iterations)``: 0 converged, 1 stalled, 2 out of iterations; ``err``
    holds the position and angle errors at ``q``.
    """
    status, E, it = _lm(K, lim, opt, Td, q, err, work, tol_pos, tol_rot, max_iter)
    if status != 0:
        return status, E, it
    ppos, prot = opt[O_POLISH_POS], opt[O_POLISH_ROT]
    if err[0] <= ppos and err[1] <= prot:
        return 0, E, it
    q0 = work[8].copy()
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
def _lm(K, lim, opt, Td, q, err, work, tol_pos, tol_rot, max_iter, evaluated=False, active_set=False):
    """The damped least-squares iterations of :func:`_descend` (``evaluated``: ``work`` already
    holds the residual and Jacobian at ``q``; ``active_set``, for the polish: a joint that the
    step would push through its limit is held there and the step re-solved without it, since
    clipping the full step is no descent for a solution pinned at a limit).
    """
    lower, upper, periodic = lim[0], lim[1], lim[2]
    T, Z, P, J, e, H, g, dq, qt, Jt, et, err_t = work
    sw = math.sqrt(opt[O_W])
    lam, lam_down, lam_up = opt[O_LAM0], opt[O_LAM_DOWN], opt[O_LAM_UP]
    floor, mu_max = opt[O_FLOOR], opt[O_MU_MAX]
    n = q.shape[0]
    if evaluated:
        E = 0.0
        for a in range(6):
            E += e[a] * e[a]
        it = 0
    else:
        E = _evaluate(K, q, Td, sw, T, Z, P, J, e, err)
        it = 1
    while True:
        if err[0] <= tol_pos and err[1] <= tol_rot:
            return 0, E, it
        if it >= max_iter:
            return 2, E, it
        mu = lam * (E + floor)
        if mu > mu_max or not _step(J, e, mu, H, g, dq):
            return 1, E, it
        for i in range(n):
            qt[i] = q[i] + dq[i]
        if active_set:
            held = False
            for i in range(n):
                if not periodic[i] and (qt[i] < lower[i] or qt[i] > upper[i]):
                    held = True
                    for a in range(6):
                        Jt[a, i] = 0.0  # (Jt is scratch until the trial point is evaluated)
                    continue
                for a in range(6):
                    Jt[a, i] = J[a, i]
            if held and _step(Jt, e, mu, H, g, dq):
                for i in range(n):
                    qt[i] = q[i] + dq[i]
        _project(qt, lower, upper, periodic)
        Et = _evaluate(K, qt, Td, sw, T, Z, P, Jt, et, err_t)
        it += 1
        if Et < E:
            stationary = E - Et <= STATIONARY * E
            q[:] = qt
            J[:, :] = Jt
            e[:] = et
            err[0], err[1] = err_t[0], err_t[1]
            E = Et
            lam *= lam_down
            if stationary and not (err[0] <= tol_pos and err[1] <= tol_rot):
                return 1, E, it
        else:
            lam *= lam_up
