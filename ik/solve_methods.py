"""``solve_ik``'s other methods: ``"analytic"`` (EAIK's closed-form candidates, each judged by
the arm's FK) and any optframe chain spec run on an :class:`IKProblem` with restarts.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from optframe.chain import as_chain
from optframe.result import Result, Stopping
from optframe.seeding import SeedLike, make_rng

from .arm import Arm
from .objective import PoseError
from .options import IKOptions
from .solve_result import (
    IKResult,
    _ChainStats,
)
from .solver import IKSolver, into_limits, same_solution
from .targets import as_target


def _solve_analytic(arm: Arm, target: Any, options: IKOptions) -> IKResult:
    """``method="analytic"``: EAIK's candidates, each judged by the arm's FK (its own
    least-squares flag is not trusted), moved into the limits unless they are released.
    """
    from .analytic import analytic_solutions

    t0 = time.perf_counter()
    target = as_target(target, arm)
    release_limits = options.release_limits
    solver = IKSolver(arm, release_limits=release_limits, tol_pos=options.tol_pos, tol_rot=options.judged_tol_rot)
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


def _solve_with_chain(arm: Arm, target: Any, seed: SeedLike, x0: Any, options: IKOptions) -> IKResult:
    """Run an optframe chain on the IK problem, restarting until success (or ``options.runs`` runs)."""
    t0 = time.perf_counter()
    problem = options.problem(arm, target)
    chain = as_chain(options.method)
    local_first = chain.stages[0].role == "local"
    rng = make_rng(seed)
    solver = IKSolver(
        arm,
        release_limits=options.release_limits,
        tol_pos=options.tol_pos,
        tol_rot=options.judged_tol_rot,
        position_only=options.position_only,
    )
    lo, span = solver.engine.sample_box
    run = _ChainRun(arm, solver, options)
    deadline = math.inf if options.max_time is None else t0 + options.max_time
    for i in range(options.runs):
        start = (
            np.asarray(x0, dtype=float)
            if (i == 0 and x0 is not None)
            else (lo + rng.random(arm.n) * span if local_first else None)
        )
        left = None if options.max_time is None else max(deadline - time.perf_counter(), 1e-3)
        res = chain.run(problem, x0=start, seed=rng, stopping=Stopping(max_evals=options.max_evals, max_time=left))
        if run.record(res, problem.errors(res.x) if np.all(np.isfinite(res.x)) else None):
            break
        if time.perf_counter() > deadline:
            run.stats.timed_out = True
            break
    best = run.found[0] if run.found else run.closest
    return solver._result(problem.target, run.found, best, run.stats, t0, chain.spec)


class _ChainRun:
    """What the restarts of a chain found: the distinct solutions, the closest failed pose, the counts."""

    def __init__(self, arm: Arm, solver: IKSolver, options: IKOptions) -> None:
        self.arm, self.solver, self.options = arm, solver, options
        self.found: list[np.ndarray] = []
        self.closest: np.ndarray | None = None
        self.closest_key = math.inf
        self.stats = _ChainStats()

    def record(self, res: Result, err: Any) -> bool:
        """Count one run with the errors of its point (None: not finite); True when the search is done."""
        self.stats.add(res)
        assert err is None or isinstance(err, PoseError)  # res.x is one point
        if err is not None and err.ok(self.options.tol_pos, self.options.judged_tol_rot):
            if not any(same_solution(self.arm, res.x, other) for other in self.found):
                self.found.append(res.x.copy())
            return not self.options.all_solutions
        if err is not None and self.solver.error_key(err.position, err.rotation) < self.closest_key:
            self.closest, self.closest_key = res.x.copy(), self.solver.error_key(err.position, err.rotation)
        return False
