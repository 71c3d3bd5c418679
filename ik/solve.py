"""``solve_ik``: solve an IK target with the default vectorised solver or any optframe method,
report the true errors, and find all distinct solutions on request.

Every result states the position error (m) and the orientation error (rad, the angle of
``R_d^T R``) of its configuration, and whether it is inside the joint limits; success means
both errors within tolerance and inside the limits. When no start converges (an unreachable
target, or too few restarts) the result is a failure that carries the closest pose found.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from optframe.seeding import SeedLike

from .arm import Arm
from .catalog import get_robot
from .objective import TOL_POS, TOL_ROT, OrientationMode, PositionMode
from .solve_batch import solve_ik_batch
from .solve_methods import _solve_analytic, _solve_with_chain
from .solve_result import (
    DEDUP_TOL,
    DEFAULT_CHAIN_RESTARTS,
    DEFAULT_METHOD,
    DEFAULT_STARTS,
    MAX_RESTARTS,
    POLISH_TOL,
    IKBatchResult,
    IKResult,
    IKSolution,
    check_count,
    check_finite_solutions,
    check_targets,
    check_tolerance,
    format_solution,
    within_arm_limits,
)
from .solver import (
    IKSolver,
    _solver,
    canonical,
    default_solver,
    into_limits,
    same_solution,
)

# The parts live in solve_result, solver, solve_methods and solve_batch; this module is their
# public path (re-exported).
__all__ = [
    "DEDUP_TOL",
    "DEFAULT_CHAIN_RESTARTS",
    "DEFAULT_METHOD",
    "DEFAULT_STARTS",
    "MAX_RESTARTS",
    "POLISH_TOL",
    "IKBatchResult",
    "IKResult",
    "IKSolution",
    "IKSolver",
    "canonical",
    "check_count",
    "check_finite_solutions",
    "check_targets",
    "check_tolerance",
    "format_solution",
    "into_limits",
    "same_solution",
    "solve_ik",
    "solve_ik_batch",
    "within_arm_limits",
]


def solve_ik(
    arm: Arm | str,
    target: Any,
    method: str = DEFAULT_METHOD,
    seed: SeedLike = None,
    tol_pos: float = TOL_POS,
    tol_rot: float = TOL_ROT,
    restarts: int | None = None,
    *,
    all_solutions: bool = False,
    release_limits: bool = False,
    x0: Any = None,
    max_time: float | None = None,
    max_evals: int = 20_000,
    orientation: OrientationMode = "frame",
    position: PositionMode = "squared",
    w_rot: float = 1.0,
    position_only: bool = False,
) -> IKResult | IKBatchResult:
    """Solve the inverse kinematics of ``arm`` for ``target``.

    Parameters
    ----------
    arm : Arm or str
        An arm or a catalog name (``"puma560"``, ``"ur5"``, ...).
    target : Target, (4, 4) array_like, (position, rotation) or dict for ``make_target``
        Or a ``(k, 4, 4)`` array of targets: :func:`solve_ik_batch` (the result is an :class:`IKBatchResult`).
    method : str
        ``"auto"`` (default): the compiled multi-start Levenberg-Marquardt of :mod:`~optframe.ik.engine`.
        ``"analytic"``: every closed-form solution from EAIK (optional ``[ik]`` extra; standard-DH revolute arms it
        decomposes, e.g. PUMA 560, UR5), each re-checked by the arm's FK (see :mod:`.analytic`). Any other value is an
        optframe spec (``"lm"``, ``"em>lm"``, ``"em-mdfp-ik"``, ``"ccd"``, ...) run on an :class:`IKProblem` through
        the evaluator, restarted from new random points (local first stage) or new seeds (global first stage).
    seed : int, SeedSequence or Generator, optional
    tol_pos, tol_rot : float
        Success tolerances: position error (m) and orientation angle (rad), finite, positive (``tol_rot`` <= pi).
    restarts : int, optional
        Starts (``"auto"``; default 400) or chain runs (other methods; default 20), from 1 to ``MAX_RESTARTS``;
        never more are used (fewer than 8 shrink the default method's batch).
    all_solutions : bool
        Keep going after the first solution and return every distinct one (distinct after wrapping revolute
        angles), each with its errors. Only for arms with finitely many solutions: at most 6 joints (3 with
        ``position_only``); a redundant arm (iiwa14, Panda) is refused, as its solutions form a continuum.
    release_limits : bool
        Ignore the revolute joint limits (angles wrapped to ``[-pi, pi)``).
    x0 : array_like, optional
        A first start.
    max_time : float, optional
        Wall-time limit (s), positive.
    max_evals : int
        Evaluation budget of one chain run (other methods), at least 1.
    orientation, position, w_rot
        The objective of other methods (see :class:`IKProblem`): ``"frame"`` orientation (default), ``"paper"`` (Eq. 2).
    position_only : bool
        Reach the target's position with any orientation: no orientation term, ``tol_rot`` ignored (the angle is
        still reported). With ``all_solutions`` only for arms of at most 3 joints (a longer arm's solutions form a
        continuum).

    Raises
    ------
    ValueError
        A tolerance, count or time not finite and positive (named in the message); all_solutions on a redundant arm.
    """
    # The common call (a pose array, default options) inline to the cached solver: the per-call cost is the floor.
    if (
        type(target) is np.ndarray
        and target.shape == (4, 4)
        and method == DEFAULT_METHOD
        and restarts is None
        and tol_pos == TOL_POS
        and tol_rot == TOL_ROT
        and not (all_solutions or position_only)
        and max_time is None
        and x0 is None
        and max_evals == 20_000
        and isinstance(arm, Arm)
        and (solver := default_solver(arm, bool(release_limits))) is not None
        and (res := solver._solve_fast(target, seed, time.perf_counter())) is not None
    ):
        return res
    arm, tol_pos, tol_rot, restarts, max_evals, max_time = _checked(
        arm, tol_pos, tol_rot, restarts, max_evals, max_time, position_only
    )
    return _dispatch(
        arm,
        target,
        method,
        seed,
        tol_pos,
        tol_rot,
        restarts,
        all_solutions,
        release_limits,
        x0,
        max_time,
        max_evals,
        orientation,
        position,
        w_rot,
        position_only,
    )


def _checked(
    arm: Arm | str,
    tol_pos: float,
    tol_rot: float,
    restarts: int | None,
    max_evals: int,
    max_time: float | None,
    position_only: bool,
) -> tuple[Arm, float, float, int | None, int, float | None]:
    """The arm and the validated tolerances, counts and time limit of :func:`solve_ik` (one-line errors)."""
    arm = get_robot(arm)
    tol_pos = check_tolerance("tol_pos", tol_pos, "m")
    if position_only:
        tol_rot = math.inf
    else:
        tol_rot = check_tolerance("tol_rot", tol_rot, "rad", upper=math.pi)
    if restarts is not None:
        restarts = check_count("restarts", restarts)
    max_evals = check_count("max_evals", max_evals, upper=10**9)
    if max_time is not None:
        max_time = check_tolerance("max_time", max_time, "s", upper=math.inf)
    return arm, tol_pos, tol_rot, restarts, max_evals, max_time


def _dispatch(
    arm: Arm,
    target: Any,
    method: str,
    seed: SeedLike,
    tol_pos: float,
    tol_rot: float,
    restarts: int | None,
    all_solutions: bool,
    release_limits: bool,
    x0: Any,
    max_time: float | None,
    max_evals: int,
    orientation: OrientationMode,
    position: PositionMode,
    w_rot: float,
    position_only: bool,
) -> IKResult | IKBatchResult:
    """The checked call to its path: the batch, the analytic method, the default method or a chain."""
    if isinstance(target, np.ndarray) and target.ndim == 3:
        if method != DEFAULT_METHOD or all_solutions or x0 is not None or max_time is not None:
            raise ValueError(
                "many targets (a (k, 4, 4) array) are solved by method='auto' for one solution each, "
                "without all_solutions, x0 or max_time"
            )
        return solve_ik_batch(
            arm,
            target,
            seed=seed,
            tol_pos=tol_pos,
            tol_rot=tol_rot,
            restarts=restarts,
            release_limits=release_limits,
            position_only=position_only,
        )
    if method == "analytic":
        return _solve_analytic(arm, target, tol_pos, tol_rot, release_limits)
    if all_solutions:
        check_finite_solutions(arm, position_only)
    if method == DEFAULT_METHOD:
        solver = _solver(
            arm,
            release_limits=release_limits,
            tol_pos=tol_pos,
            tol_rot=tol_rot,
            restarts=DEFAULT_STARTS if restarts is None else int(restarts),
            position_only=position_only,
        )
        return solver.solve(target, seed=seed, all_solutions=all_solutions, x0=x0, max_time=max_time)
    return _solve_with_chain(
        arm,
        target,
        method,
        seed,
        tol_pos,
        tol_rot,
        DEFAULT_CHAIN_RESTARTS if restarts is None else int(restarts),
        all_solutions,
        release_limits,
        x0,
        max_time,
        max_evals,
        orientation,
        position,
        w_rot,
        position_only,
    )
