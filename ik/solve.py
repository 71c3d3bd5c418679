"""``solve_ik``: solve an IK target with the default vectorised solver or any optframe method,
report the true errors, and find all distinct solutions on request.

Every result states the position error (m) and the orientation error (rad, the angle of
``R_d^T R``) of its configuration, and whether it is inside the joint limits; success means
both errors within tolerance and inside the limits. When no start converges (an unreachable
target, or too few restarts) the result is a failure that carries the closest pose found.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from optframe.seeding import SeedLike

from .arm import Arm
from .catalog import get_robot
from .objective import OrientationMode, PositionMode
from .options import DEFAULT_OPTIONS, OPTION_NAMES, IKOptions, resolve_options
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
    "IKOptions",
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
    method: str = DEFAULT_OPTIONS.method,
    seed: SeedLike = None,
    tol_pos: float = DEFAULT_OPTIONS.tol_pos,
    tol_rot: float = DEFAULT_OPTIONS.tol_rot,
    restarts: int | None = DEFAULT_OPTIONS.restarts,
    *,
    all_solutions: bool = DEFAULT_OPTIONS.all_solutions,
    release_limits: bool = DEFAULT_OPTIONS.release_limits,
    x0: Any = None,
    max_time: float | None = DEFAULT_OPTIONS.max_time,
    max_evals: int = DEFAULT_OPTIONS.max_evals,
    orientation: OrientationMode = DEFAULT_OPTIONS.orientation,
    position: PositionMode = DEFAULT_OPTIONS.position,
    w_rot: float = DEFAULT_OPTIONS.w_rot,
    position_only: bool = DEFAULT_OPTIONS.position_only,
    options: IKOptions | None = None,
) -> IKResult | IKBatchResult:
    """Solve the inverse kinematics of ``arm`` for ``target``.

    Parameters
    ----------
    arm : Arm or str
        An arm or a catalog name (``"puma560"``, ``"ur5"``, ...).
    target : Target, (4, 4) array_like, (position, rotation) or dict for ``make_target``
        Or a ``(k, 4, 4)`` array of targets: :func:`solve_ik_batch` (the result is an :class:`IKBatchResult`).
    seed : int, SeedSequence or Generator, optional
    x0 : array_like, optional
        A first start.
    method, tol_pos, tol_rot, restarts, all_solutions, release_limits, max_time, max_evals
        The options of the solve: the fields of :class:`IKOptions` (documented there, with their defaults).
    orientation, position, w_rot, position_only
        The objective's options, also fields of :class:`IKOptions`.
    options : IKOptions, optional
        All the options in one object; the keywords above must then keep their defaults.

    Raises
    ------
    ValueError
        An option out of its range (named in the message, see :class:`IKOptions`); all_solutions on a redundant arm.
    """
    # The common call (a pose array, every option at its default) goes straight to the arm's
    # cached solver: the per-call cost is the floor. (The tuples are in _FAST_NAMES' order.)
    if (
        options is None
        and x0 is None
        and (method, restarts, tol_pos, tol_rot, all_solutions, position_only, max_time) == _FAST_DEFAULTS[0]
        and (max_evals, orientation, position, w_rot) == _FAST_DEFAULTS[1]
        and (res := _solve_fast(arm, target, seed, release_limits)) is not None
    ):
        return res
    arm = get_robot(arm)
    # The option keywords by name, as the signature lists them (IKOptions checks them, or
    # resolve_options refuses a changed one beside options=).
    by_name = {name: value for name, value in locals().items() if name in OPTION_NAMES}
    return _dispatch(arm, target, seed, x0, resolve_options(options, by_name))


#: The options the fast path compares (release_limits it takes either way), and their defaults
#: in two tuples (each compared in one line).
_FAST_NAMES = (
    "method",
    "restarts",
    "tol_pos",
    "tol_rot",
    "all_solutions",
    "position_only",
    "max_time",
    "max_evals",
    "orientation",
    "position",
    "w_rot",
)
_FAST_DEFAULTS = tuple(
    tuple(getattr(DEFAULT_OPTIONS, name) for name in part) for part in (_FAST_NAMES[:7], _FAST_NAMES[7:])
)


def _solve_fast(arm: Arm | str, target: Any, seed: SeedLike, release_limits: bool) -> IKResult | None:
    """The default solve of an exact pose array by the arm's cached default solver, or None
    (no such solver yet, or not an exact rigid transform: the checked path then solves it).
    """
    if (
        type(target) is np.ndarray
        and target.shape == (4, 4)
        and isinstance(arm, Arm)
        and (solver := default_solver(arm, bool(release_limits))) is not None
    ):
        return solver._solve_fast(target, seed, time.perf_counter())
    return None


def _dispatch(arm: Arm, target: Any, seed: SeedLike, x0: Any, options: IKOptions) -> IKResult | IKBatchResult:
    """The checked call to its path: the batch, the analytic method, the default method or a chain."""
    if isinstance(target, np.ndarray) and target.ndim == 3:
        options.check_many_targets(x0)
        return solve_ik_batch(arm, target, seed=seed, options=options)
    if options.method == "analytic":
        return _solve_analytic(arm, target, options)
    if options.all_solutions:
        check_finite_solutions(arm, options.position_only)
    if options.method == DEFAULT_METHOD:
        solver = options.solver(arm)
        return solver.solve(target, seed=seed, all_solutions=options.all_solutions, x0=x0, max_time=options.max_time)
    return _solve_with_chain(arm, target, seed, x0, options)
