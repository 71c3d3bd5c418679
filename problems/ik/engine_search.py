"""The restart driver of the compiled IK engine (see :mod:`.engine`): groups of screened
starts, the stop rules (first solution, stall, saturation, known count, time) and the entry
kernels for one target, a batch (``prange``) and the default single solve.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit, objmode, prange

from .engine_kernels import _next, _screen_error
from .engine_lm import (
    O_ALL,
    O_DEADLINE,
    O_FAIL_REPEAT,
    O_FAIL_RTOL,
    O_KEEP,
    O_MAX_ITER,
    O_MAX_SOL,
    O_MAX_STARTS,
    O_PATIENCE,
    O_SCREEN,
    O_TOL_POS,
    O_TOL_ROT,
    O_W,
    _descend,
    _project,
)

#: Joint configurations closer than this (max |wrapped difference|) are one solution.
DEDUP_TOL = 1e-4

# Stop reasons (stats[3]).
SOLVED, BUDGET, STALL_RULE, SATURATED, COUNT_REACHED, TIMED_OUT = range(6)


@njit(cache=True)
def _same(a, b, rev):
    for i in range(a.shape[0]):
        d = a[i] - b[i]
        if rev[i]:
            d = ((d + math.pi) % (2.0 * math.pi)) - math.pi
        if abs(d) > DEDUP_TOL:
            return False
    return True


@njit(cache=True)
def _now():
    with objmode(t="float64"):
        t = _perf_counter()
    return t


def _perf_counter() -> float:
    return time.perf_counter()


@njit(cache=True)
def _workspace(n):
    """The scratch of one start (see :func:`~.engine_lm._lm`): ``T, Z, P, J, e, H, g, dq, qt,
    Jt, et, err_t``.
    """
    return (np.zeros((3, 4, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((6, n)), np.empty(6),
            np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n), np.empty((6, n)), np.empty(6), np.empty(2))


@njit(cache=True)
def _draw_group(state, slo, sspan, cand):
    """A group of uniform samples of the sampling box into ``cand (group, n)``."""
    for j in range(cand.shape[0]):
        for i in range(cand.shape[1]):
            cand[j, i] = slo[i] + _next(state) * sspan[i]


@njit(cache=True)
def _rank_group(K, cand, Td, w, T, Z, P, score):
    """The order of ``cand`` by the Jacobian-free screening error, best first."""
    for j in range(cand.shape[0]):
        score[j] = _screen_error(K, cand[j], Td, w, T, Z, P)
    return np.argsort(score)


@njit(cache=True)
def _add_solution(q, err, rev, sols, sol_err, n_sol):
    """Record ``q`` (with its errors) if it is a new solution and there is room; returns the
    solution count (unchanged when ``q`` is known or ``sols`` is full).
    """
    for s in range(n_sol):
        if _same(q, sols[s], rev):
            return n_sol
    if n_sol < sols.shape[0]:
        sols[n_sol] = q
        sol_err[n_sol, 0], sol_err[n_sol, 1] = err[0], err[1]
        return n_sol + 1
    return n_sol


@njit(cache=True)
def _stall_tally(E, stall_E, stall_count, fail_rtol):
    """The stall rule's count: a failed start ending within ``fail_rtol`` of the lowest stalled
    residual adds one; a clearly lower one restarts the count. Returns ``(stall_E, count)``.
    """
    if E < stall_E * (1.0 - fail_rtol):
        return E, 1
    if E <= stall_E * (1.0 + fail_rtol):
        return stall_E, stall_count + 1
    return stall_E, stall_count


@njit(cache=True)
def _book_start(opt, status, E, q, err, rev, sols, sol_err, n_sol, since_new, stall_E, stall_count):
    """Book one finished start against the stop rules (module docstring of :mod:`.engine`).

    Returns ``(n_sol, since_new, stall_E, stall_count, reason)``; ``reason`` is ``BUDGET`` when
    the search goes on.
    """
    find_all, patience, max_sol = opt[O_ALL] > 0, int(opt[O_PATIENCE]), int(opt[O_MAX_SOL])
    fail_repeat, fail_rtol = int(opt[O_FAIL_REPEAT]), opt[O_FAIL_RTOL]
    if status == 0:
        k = _add_solution(q, err, rev, sols, sol_err, n_sol)
        since_new = 0 if k > n_sol else since_new + 1
        n_sol = k
        if not find_all:
            return n_sol, since_new, stall_E, stall_count, SOLVED
        if max_sol > 0 and n_sol >= max_sol:
            return n_sol, since_new, stall_E, stall_count, COUNT_REACHED
    elif n_sol > 0:
        since_new += 1  # (the saturation rule counts every start after the last new solution)
    elif fail_repeat > 0:
        # The stall rule: failed starts ending again and again at the lowest residual.
        stall_E, stall_count = _stall_tally(E, stall_E, stall_count, fail_rtol)
        if stall_count >= fail_repeat:
            return n_sol, since_new, stall_E, stall_count, STALL_RULE
    if find_all and n_sol > 0 and since_new >= patience:
        return n_sol, since_new, stall_E, stall_count, SATURATED
    return n_sol, since_new, stall_E, stall_count, BUDGET


# ------------------------------------------------------------------------ one target
@njit(cache=True)
def _solve_one(K, lim, opt, Td, seed, x0, sols, sol_err, best_q, stats):
    """A multi-start solve of one target (see the module docstring of :mod:`.engine`).

    ``x0`` (n,) is a first start when finite. Solutions go to ``sols (m, n)`` with their
    errors in ``sol_err (m, 2)``; ``best_q`` gets the lowest-residual point (the closest pose
    when nothing converged). ``stats``: solutions, starts, iterations, stop reason, lowest E.
    """
    lower, upper, periodic, slo, sspan = lim
    n = x0.shape[0]
    tol_pos, tol_rot, w = opt[O_TOL_POS], opt[O_TOL_ROT], opt[O_W]
    max_iter, screen, keep = int(opt[O_MAX_ITER]), int(opt[O_SCREEN]), int(opt[O_KEEP])
    max_starts, deadline = int(opt[O_MAX_STARTS]), opt[O_DEADLINE]
    timed = deadline < np.inf
    rev = K[8]
    work = _workspace(n)
    T, Z, P = work[0], work[1], work[2]
    state = np.empty(1, dtype=np.uint64)
    state[0] = seed
    group = max(screen, keep)
    cand = np.empty((group, n))
    score = np.empty(group)
    order = np.arange(group)
    q = np.empty(n)
    err = np.empty(2)
    n_sol, starts, iters, reason = 0, 0, 0, BUDGET
    best_E, stall_E, stall_count, since_new = np.inf, np.inf, 0, 0
    use_x0 = np.isfinite(x0).all()
    while starts < max_starts:
        # A group of starts: the best `keep` of `screen` uniform samples (or `keep` uniform ones).
        _draw_group(state, slo, sspan, cand)
        if screen > 0:
            order = _rank_group(K, cand, Td, w, T, Z, P, score)
        for r in range(keep):
            if starts >= max_starts:
                break
            if use_x0:
                q[:] = x0
                use_x0 = False
            else:
                q[:] = cand[order[r]]
            _project(q, lower, upper, periodic)
            starts += 1
            status, E, k = _descend(K, lim, opt, Td, q, err, work, tol_pos, tol_rot, max_iter)
            iters += k
            if E < best_E:
                best_E = E
                best_q[:] = q
            n_sol, since_new, stall_E, stall_count, reason = _book_start(
                opt, status, E, q, err, rev, sols, sol_err, n_sol, since_new, stall_E, stall_count)
            if reason != BUDGET:
                break
            if timed and _now() > deadline:
                reason = TIMED_OUT
                break
        if reason != BUDGET:
            break
    stats[0], stats[1], stats[2], stats[3] = n_sol, starts, iters, reason
    stats[4] = best_E


@njit(cache=True, parallel=True)
def solve_many(K, lim, opt, Td, seeds, X0, Q, status, stats):
    """First solutions of ``k`` targets ``Td (k, 4, 4)``, one thread per target (``prange``).

    ``Q (k, n)`` gets each target's solution (or closest pose), ``status (k, 2)`` its
    position and angle errors, ``stats (k, 5)`` as in :func:`_solve_one`.
    """
    k = Td.shape[0]
    n = X0.shape[1]
    for j in prange(k):
        sols = np.empty((1, n))
        sol_err = np.empty((1, 2))
        best = np.empty(n)
        st = np.empty(5)
        _solve_one(K, lim, opt, Td[j], seeds[j], X0[j], sols, sol_err, best, st)
        if st[0] > 0:
            Q[j] = sols[0]
            status[j, 0], status[j, 1] = sol_err[0, 0], sol_err[0, 1]
        else:
            Q[j] = best
            status[j, 0] = status[j, 1] = np.nan
        stats[j] = st


@njit(cache=True)
def solve_one(K, lim, opt, Td, seed, x0, max_solutions):
    """One target, on the calling thread: ``(solutions (s, n), errors (s, 2), best_q, stats)``."""
    n = x0.shape[0]
    sols = np.empty((max_solutions, n))
    sol_err = np.empty((max_solutions, 2))
    best = np.empty(n)
    st = np.empty(5)
    _solve_one(K, lim, opt, Td, seed, x0, sols, sol_err, best, st)
    s = int(st[0])
    return sols[:s].copy(), sol_err[:s].copy(), best, st


@njit(cache=True)
def solve_first(K, lim, opt, Td, seed, canon):
    """The default single solve in one call (the per-call cost is the floor here).

    Returns ``(n + 7,)``: the solution (or closest pose) with revolute angles replaced by
    their ``[-pi, pi)`` representative where ``canon`` and that is inside the limits, then its
    position and angle errors (nan if nothing converged), starts, iterations, stop reason,
    inside the limits (1/0), and 1 if ``Td`` was a rigid transform to 1e-12 (else 0 and no
    solve: the caller validates it the slow way).
    """
    lower, upper = lim[0], lim[1]
    rev = K[8]
    n = lower.shape[0]
    out = np.full(n + 7, np.nan)
    if not _rigid(Td):
        out[n + 6] = 0.0
        return out
    out[n + 6] = 1.0
    sols = np.empty((1, n))
    sol_err = np.empty((1, 2))
    best = np.empty(n)
    st = np.empty(5)
    _solve_one(K, lim, opt, Td, seed, np.full(n, np.nan), sols, sol_err, best, st)
    q = out[:n]
    if st[0] > 0:
        q[:] = sols[0]
        out[n], out[n + 1] = sol_err[0, 0], sol_err[0, 1]
    else:
        q[:] = best
    inside = 1.0
    for i in range(n):
        if canon and rev[i]:
            w = ((q[i] + math.pi) % (2.0 * math.pi)) - math.pi
            if lower[i] <= w <= upper[i]:
                q[i] = w
        if not (lower[i] <= q[i] <= upper[i]):
            inside = 0.0
    out[n + 2], out[n + 3], out[n + 4], out[n + 5] = st[1], st[2], st[3], inside
    return out


@njit(cache=True)
def _rigid(T):
    for a in range(4):
        for b in range(4):
            if not np.isfinite(T[a, b]):
                return False
    if T[3, 0] != 0.0 or T[3, 1] != 0.0 or T[3, 2] != 0.0 or T[3, 3] != 1.0:
        return False
    for a in range(3):
        for b in range(3):
            d = T[0, a] * T[0, b] + T[1, a] * T[1, b] + T[2, a] * T[2, b] - (1.0 if a == b else 0.0)
            if abs(d) > 1e-12:
                return False
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return det > 0.0
