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
    _workspace,
)

#: Joint configurations closer than this (max |wrapped difference|) are one solution.
DEDUP_TOL = 1e-4

# Stop reasons (stats[3]).
SOLVED, BUDGET, STALL_RULE, SATURATED, COUNT_REACHED, TIMED_OUT = range(6)


# ------------------------------------------------------------------------ the search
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
def _draw_group(state, lim, cand):
    """A group of uniform samples of the sampling box (``lim[3]`` + ``lim[4]`` U) into ``cand``."""
    slo, sspan = lim[3], lim[4]
    for j in range(cand.shape[0]):
        for i in range(cand.shape[1]):
            cand[j, i] = slo[i] + _next(state) * sspan[i]


@njit(cache=True)
def _rank_group(K, cand, Td, w, T, Z, P, score, order):
    """``order``: the indices of ``cand`` by the Jacobian-free screening error, best first (an
    insertion sort, stable: a group is small).
    """
    for j in range(cand.shape[0]):
        s = _screen_error(K, cand[j], Td, w, T, Z, P)
        score[j] = s
        r = j
        while r > 0 and score[order[r - 1]] > s:
            order[r] = order[r - 1]
            r -= 1
        order[r] = j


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
    """Book one finished start against the stop rules (see the module docstring).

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


@njit(cache=True)
def _all_finite(x):
    for v in x:
        if not math.isfinite(v):
            return False
    return True


# ------------------------------------------------------------------------ one target
@njit(cache=True)
def _solve_one(K, lim, opt, Td, seed, x0, sols, sol_err, best_q, stats):
    """A multi-start solve of one target (see the module docstring).

    ``x0`` (n,) is a first start when finite. Solutions go to ``sols (m, n)`` with their
    errors in ``sol_err (m, 2)``; ``best_q`` gets the lowest-residual point (the closest pose
    when nothing converged). ``stats``: solutions, starts, iterations, stop reason, lowest E.
    """
    n = x0.shape[0]
    tol_pos, tol_rot, w = opt[O_TOL_POS], opt[O_TOL_ROT], opt[O_W]
    max_iter, screen, keep = int(opt[O_MAX_ITER]), int(opt[O_SCREEN]), int(opt[O_KEEP])
    max_starts, deadline = int(opt[O_MAX_STARTS]), opt[O_DEADLINE]
    timed = deadline < np.inf
    group = max(screen, keep)
    work, q0, cand, score, q, err = _workspace(n, group)
    T, Z, P = work[0], work[1], work[2]
    order = np.arange(group)
    state = np.full(1, seed, dtype=np.uint64)
    n_sol, starts, iters, reason = 0, 0, 0, BUDGET
    best_E, stall_E, stall_count, since_new = np.inf, np.inf, 0, 0
    use_x0 = _all_finite(x0)
    while starts < max_starts and reason == BUDGET:
        # A group of starts: the best `keep` of `screen` uniform samples (or `keep` uniform ones).
        _draw_group(state, lim, cand)
        if screen > 0:
            _rank_group(K, cand, Td, w, T, Z, P, score, order)
        for r in range(min(keep, max_starts - starts)):
            q[:] = x0 if use_x0 else cand[order[r]]
            use_x0 = False
            _project(q, lim)
            starts += 1
            status, E, k = _descend(K, lim, opt, Td, q, err, work, q0, tol_pos, tol_rot, max_iter)
            iters += k
            if E < best_E:
                best_E = E
                best_q[:] = q
            n_sol, since_new, stall_E, stall_count, reason = _book_start(
                opt, status, E, q, err, K[1], sols, sol_err, n_sol, since_new, stall_E, stall_count
            )
            if reason == BUDGET and timed and _now() > deadline:
                reason = TIMED_OUT
            if reason != BUDGET:
                break
    stats[0], stats[1], stats[2], stats[3], stats[4] = n_sol, starts, iters, reason, best_E


@njit(cache=True, parallel=True)
def solve_many(K, lim, opt, Td, seeds, X0, Q, status, stats):
    """First solutions of ``k`` targets ``Td (k, 4, 4)``, one thread per target (``prange``).

    ``Q (k, n)`` gets each target's solution (or closest pose), ``status (k, 2)`` its
    position and angle errors, ``stats (k, 5)`` as in :func:`_solve_one`.
    """
    k = Td.shape[0]
    n = X0.shape[1]
    for j in prange(k):
        sols = Q[j : j + 1]  # (the solution goes straight to its row)
        sol_err = status[j : j + 1]
        best = np.empty(n)
        _solve_one(K, lim, opt, Td[j], seeds[j], X0[j], sols, sol_err, best, stats[j])
        if stats[j, 0] == 0:
            Q[j] = best
            status[j, 0] = status[j, 1] = np.nan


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
def solve_first(K, lim, opt, Td, seed, canon, out):
    """The default single solve in one call (the per-call cost is the floor here), into
    ``out (n + 7,)``: the solution (or closest pose) with revolute angles replaced by their
    ``[-pi, pi)`` representative where ``canon`` and that is inside the limits, then its
    position and angle errors (nan if nothing converged), starts, iterations, stop reason,
    inside the limits (1/0), and 1 if ``Td`` was a rigid transform to 1e-12 (else 0 and no
    solve: the caller validates it the slow way). ``seed`` is the stream's word as an int64
    (its bits; see :meth:`CompiledLM.first`).
    """
    n = lim.shape[1]
    out[:] = np.nan
    out[n + 6] = 1.0 if _rigid(Td) else 0.0
    if out[n + 6] == 0.0:
        return
    buf = np.full(2 * n + 5, np.nan)  # the closest pose, an absent x0, the stats
    best, x0, st = buf[:n], buf[n : 2 * n], buf[2 * n :]
    q = out[:n]
    _solve_one(K, lim, opt, Td, np.uint64(seed), x0, q.reshape((1, n)), out[n : n + 2].reshape((1, 2)), best, st)
    if st[0] == 0:
        q[:] = best
    inside = 1.0
    lower, upper, rev = lim[0], lim[1], K[1]
    for i in range(n):
        if canon and rev[i]:
            w = ((q[i] + math.pi) % (2.0 * math.pi)) - math.pi
            if lower[i] <= w <= upper[i]:
                q[i] = w
        if not (lower[i] <= q[i] <= upper[i]):
            inside = 0.0
    out[n + 2], out[n + 3], out[n + 4], out[n + 5] = st[1], st[2], st[3], inside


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
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    return det > 0.0
