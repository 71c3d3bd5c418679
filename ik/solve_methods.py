"""``solve_ik``'s other methods: ``"analytic"`` (EAIK's closed-form candidates, each judged by
the arm's FK) and any optframe chain spec run on an :class:`IKProblem` with restarts.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from optframe.chain import as_chain
from optframe.result import Stopping
from optframe.seeding import SeedLike, make_rng

from .arm import Arm
from .objective import IKProblem, OrientationMode, PoseError, PositionMode
from .solve_result import (
    IKResult,
    _ChainStats,
)
from .solver import IKSolver, into_limits, same_solution
from .targets import as_target


def _solve_analytic(arm: Arm, target: Any, tol_pos: float, tol_rot: float, release_limits: bool) -> IKResult:
    """``method="analytic"``: EAIK's candidates, each judged by the arm's FK (its own
    least-squares flag is not trusted), moved into the limits unless they are released.
    """
    from .analytic import analytic_solutions

    t0 = time.perf_counter()
    target = as_target(target, arm)
    solver = IKSolver(arm, release_limits=release_limits, tol_pos=tol_pos, tol_rot=tol_rot)
    Q = analytic_solutions(arm, target.T)
    found: list[np.ndarray] = []
    for q in Q:
        q = q if release_limits else into_limits(arm, q, solver.lower, solver.upper)
        if q is not None and not any(same_solution(arm, q, o) for o in found):
            found.append(q)
    checked = [s.q for s in solver.describe(target, found) if s.success]
    closest = found[0] if found else (Q[0] if len(Q) else None)
    stats = _ChainStats(starts=1, iterations=0, evaluations=len(Q))
    return solver._result(target, checked, checked[0] if checked else closest, stats, t0, "analytic")


def _solve_with_chain(
    arm: Arm,
    target: Any,
    method: str,
    seed: SeedLike,
    tol_pos: float,
    tol_rot: float,
    restarts: int,
    all_solutions: bool,
    release_limits: bool,
    x0: Any,
    max_time: float | None,
    max_evals: int,
    orientation: OrientationMode,
    position: PositionMode,
    w_rot: float,
    position_only: bool,
) -> IKResult:
    """Run an optframe chain on the IK problem, restarting until success (or ``restarts`` runs)."""
    t0 = time.perf_counter()
    problem = IKProblem(
        arm,
        target,
        position=position,
        orientation=orientation,
        w_rot=w_rot,
        release_limits=release_limits,
        tol_pos=tol_pos,
        tol_rot=tol_rot,
        position_only=position_only,
    )
    chain = as_chain(method)
    local_first = chain.stages[0].role == "local"
    rng = make_rng(seed)
    solver = IKSolver(arm, release_limits=release_limits, tol_pos=tol_pos, tol_rot=tol_rot, position_only=position_only)
    lo, span = solver.engine.sample_box
    found: list[np.ndarray] = []
    closest, closest_key = None, math.inf
    stats = _ChainStats()
    deadline = math.inf if max_time is None else t0 + max_time
    for run in range(restarts):
        start = (
            np.asarray(x0, dtype=float)
            if (run == 0 and x0 is not None)
            else (lo + rng.random(arm.n) * span if local_first else None)
        )
        left = None if max_time is None else max(deadline - time.perf_counter(), 1e-3)
        res = chain.run(problem, x0=start, seed=rng, stopping=Stopping(max_evals=max_evals, max_time=left))
        stats.add(res)
        err = problem.errors(res.x) if np.all(np.isfinite(res.x)) else None
        assert err is None or isinstance(err, PoseError)  # res.x is one point
        if err is not None and err.ok(tol_pos, tol_rot):
            if not any(same_solution(arm, res.x, other) for other in found):
                found.append(res.x.copy())
            if not all_solutions:
                break
        elif err is not None and solver.error_key(err.position, err.rotation) < closest_key:
            closest, closest_key = res.x.copy(), solver.error_key(err.position, err.rotation)
        if time.perf_counter() > deadline:
            stats.timed_out = True
            break
    return solver._result(problem.target, found, found[0] if found else closest, stats, t0, chain.spec)
