"""``solve_ik_batch``: many targets in one call, one solution each, on all numba threads."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from optframe.seeding import SeedLike

from .arm import Arm
from .catalog import get_robot
from .options import DEFAULT_OPTIONS, IKOptions, resolve_options
from .solve_result import IKBatchResult, check_targets
from .solver import IKSolver, canonical
from .targets import rotation_angle


def solve_ik_batch(
    arm: Arm | str,
    targets: Any,
    *,
    seed: SeedLike = None,
    tol_pos: float = DEFAULT_OPTIONS.tol_pos,
    tol_rot: float = DEFAULT_OPTIONS.tol_rot,
    restarts: int | None = DEFAULT_OPTIONS.restarts,
    release_limits: bool = DEFAULT_OPTIONS.release_limits,
    position_only: bool = DEFAULT_OPTIONS.position_only,
    options: IKOptions | None = None,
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
        As for :func:`solve_ik`, fields of :class:`IKOptions` (``restarts``: starts allowed to each target).
    options : IKOptions, optional
        The options in one object (the keywords above then keep their defaults): method ``"auto"``, without
        ``all_solutions`` or ``max_time``; the options of other methods are not used.

    Returns
    -------
    IKBatchResult
    """
    t0 = time.perf_counter()
    arm = get_robot(arm)
    keywords = dict(
        tol_pos=tol_pos, tol_rot=tol_rot, restarts=restarts, release_limits=release_limits, position_only=position_only
    )
    options = resolve_options(options, keywords)
    options.check_many_targets()
    T = check_targets(targets)
    solver = options.solver(arm)
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        seed = np.random.SeedSequence(int(seed))  # one word per target, not the single-solve shortcut
    Q, errs, stats = solver.engine.solve_many(
        T, seed, tol_pos=solver.tol_pos, tol_rot=solver.tol_rot, max_starts=solver.restarts
    )
    return _batch_result(arm, solver, T, Q, errs, stats, t0)


def _batch_result(
    arm: Arm, solver: IKSolver, T: np.ndarray, Q: np.ndarray, errs: np.ndarray, stats: np.ndarray, t0: float
) -> IKBatchResult:
    """The batch's rows: canonical angles, the true errors, the limits and success per target."""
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
