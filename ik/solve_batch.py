"""``solve_ik_batch``: many targets in one call, one solution each, on all numba threads."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from optframe.seeding import SeedLike

from .arm import Arm
from .catalog import get_robot
from .objective import TOL_POS, TOL_ROT
from .solve_result import (
    DEFAULT_STARTS,
    IKBatchResult,
    check_count,
    check_targets,
    check_tolerance,
)
from .solver import _solver, canonical
from .targets import rotation_angle


def solve_ik_batch(
    arm: Arm | str,
    targets: Any,
    *,
    seed: SeedLike = None,
    tol_pos: float = TOL_POS,
    tol_rot: float = TOL_ROT,
    restarts: int | None = None,
    release_limits: bool = False,
    position_only: bool = False,
) -> IKBatchResult:
    """Solve many targets in one call, on all cores, one solution each.

    The targets are split over numba's threads (``numba.set_num_threads`` or the
    ``NUMBA_NUM_THREADS`` environment variable choose how many); each target has its own
    random stream from ``seed`` (one word per target from its ``SeedSequence``), so the
    arrays returned do not depend on the number of threads. Same options as :func:`solve_ik`.

    Parameters
    ----------
    arm : Arm or str
    targets : (k, 4, 4) array_like
        Exact rigid transforms (rounded rotations: project each with ``make_target``).
    seed : int, SeedSequence or Generator, optional
    tol_pos, tol_rot, restarts, release_limits, position_only
        As for :func:`solve_ik` (``restarts``: starts allowed to each target).

    Returns
    -------
    IKBatchResult
    """
    t0 = time.perf_counter()
    arm = get_robot(arm)
    tol_pos = check_tolerance("tol_pos", tol_pos, "m")
    tol_rot = math.inf if position_only else check_tolerance("tol_rot", tol_rot, "rad", upper=math.pi)
    restarts = DEFAULT_STARTS if restarts is None else check_count("restarts", restarts)
    T = check_targets(targets)
    solver = _solver(
        arm,
        release_limits=release_limits,
        tol_pos=tol_pos,
        tol_rot=tol_rot,
        restarts=restarts,
        position_only=position_only,
    )
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        seed = np.random.SeedSequence(int(seed))  # one word per target, not the single-solve shortcut
    Q, errs, stats = solver.engine.solve_many(
        T, seed, tol_pos=solver.tol_pos, tol_rot=solver.tol_rot, max_starts=restarts
    )
    if solver._wide:
        Q = canonical(arm, Q, solver.lower, solver.upper)
    pos, rot = _errors(arm, T, Q, errs)
    inside = np.all((Q >= solver.lower) & (Q <= solver.upper), axis=1)
    success = (pos <= solver.tol_pos) & (rot <= solver.tol_rot) & inside
    return IKBatchResult(
        q=Q,
        success=success,
        position_error=pos,
        rotation_error=rot,
        inside_limits=inside,
        starts=stats[:, 1].astype(np.int64),
        iterations=stats[:, 2].astype(np.int64),
        arm=arm.name,
        tol_pos=solver.tol_pos,
        tol_rot=solver.tol_rot,
        time=time.perf_counter() - t0,
    )


def _errors(arm: Arm, T: np.ndarray, Q: np.ndarray, errs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and angle errors of the returned configurations: the engine's, computed at each
    solution (as for a single solve; its FK is tested against :meth:`Arm.fk`), and the numpy
    FK's for the closest poses of targets where nothing converged (the engine reports none).
    The numpy FK of every row would cost a fifth of the batch on two threads.
    """
    pos, rot = errs[:, 0].copy(), errs[:, 1].copy()
    missing = np.flatnonzero(np.isnan(pos))
    if missing.size:
        F = arm.fk(Q[missing])
        pos[missing] = np.linalg.norm(F[:, :3, 3] - T[missing, :3, 3], axis=1)
        rot[missing] = rotation_angle(T[missing, :3, :3], F[:, :3, :3])
    return pos, rot
