"""The compiled IK engine: forward kinematics, geometric Jacobian and a multi-start damped
least-squares (Levenberg-Marquardt) solve, as numba kernels (``@njit(cache=True)``).

This is the one implementation of the default ``solve_ik`` method. The batched numpy FK and
Jacobian of :class:`~optframe.ik.arm.Arm` are the public, readable reference for
arrays of configurations; the kernels here are tested against them (tests/test_ik_engine.py).

The arm, in arrays
    An :class:`Arm` on the general serial-chain form ``base F_1 M_1(q_1) ... M_n(q_n) F_{n+1}
    tool`` is handed to the kernels as ``A_0 J_1(q_1) A_1 ... J_n(q_n) A_n``, each motion
    ``J_i`` a rotation about or a translation along the local z axis: the frame change taking
    z to the joint axis ``u_i`` and the joint offset are folded into the constant 3x4 matrices
    ``A_i`` (:func:`~.engine_kernels.chain_arrays`). A revolute joint then mixes two columns of
    the running frame and a prismatic one moves its origin, and each joint's world axis is the
    frame's z column. So every arm ``SerialChain`` describes (any joint count, revolute and
    prismatic, base and tool, general axes) runs through the same kernels.

Residual and step (Wampler 1986; Sugihara 2011)
    ``e = [P_d - P_h; sqrt(w) log(R_d R_h^T)]`` with the matching rows of the geometric
    Jacobian ``J``; the step solves ``(J^T J + mu I) dq = J^T e`` (Cholesky). The damping
    follows Sugihara: ``mu = lam (E + mu_floor)`` with ``E = e.e``, so the step tends to
    Gauss-Newton (quadratic convergence) as ``E`` goes to 0; ``lam`` shrinks after an accepted
    step and grows after a rejected one. New points are projected onto the joint limits, or
    wrapped to ``[-pi, pi)`` for periodic (released or unlimited) revolute joints.

Starts and screening
    Starts come in groups: ``screen`` uniform samples of the sampling box are ranked by a
    Jacobian-free pose error and the best ``keep`` are run, best first (``screen <= keep``: the
    group is uniform). A start ends converged (both errors within tolerance), stalled (damping
    beyond ``mu_max``, or an accepted step that improves ``E`` by less than ``STATIONARY`` of
    itself: a local minimum or a point pinned by a limit) or after ``max_iter`` iterations.

Polish
    A converged start is driven on by Gauss-Newton-like steps (at most 25) until both errors
    are at most ``polish`` (default 1e-10 m / 1e-10 rad) or no step improves ``E`` (the arm's
    conditioning then sets the floor, and the errors reached are what is reported). A joint
    the step would push through its limit is held there and the step re-solved without it
    (clipping the full step stalls a solution pinned at a limit at ~1e-7).

Fast failure (the stall rule)
    An unreachable target makes every start stall at a local minimum of ``E > 0``; the closest
    poses repeat. The search stops as unreachable once ``fail_repeat`` stalled starts have ended
    within a relative ``fail_rtol`` of the lowest stalled residual, no start having converged.
    A reachable target is stopped by this rule only if its global minimum's basin is missed
    while one nonzero local minimum is hit ``fail_repeat`` times (default 20: 5 of 10,000 random
    reachable targets on random 5-joint chains, 14 with 10; the catalog arms stay at 100 %). A
    failure is never reported as a success: success is judged on the returned configuration's
    errors and limits.

All solutions (the saturation rule)
    Every converged start is polished and recorded if new (revolute differences wrapped, at
    most ``DEDUP_TOL`` apart is the same solution). The search stops when the arm's known
    solution count is reached, or after ``patience`` consecutive starts (converged or not)
    found no new solution. If a missing solution is reached by a fraction ``f`` of all starts,
    the chance it is missed when the rule fires is ``(1 - f)^patience``: for the default
    ``patience = 200``, 1.8 % at ``f = 0.02`` and under 0.004 % at ``f = 0.05``. (48 missed
    3 of the 218 closed-form solutions of 30 random UR5 poses; 200 missed none, and the
    median time is unchanged, as most searches end at the known count.) With the limits on
    and a known count, the released arm is searched and its solutions moved by whole turns
    into the limits (those that cannot be are outside them), so no start is spent against a
    limit.

Random numbers
    Each solve draws from its own splitmix64 stream seeded by one 64-bit word, so a result is
    fixed by its seed whatever the number of threads (targets of a batch are seeded per
    target).

The modules
    :mod:`.engine_kernels` (the random stream, the arm's kernel form, FK, Jacobian, pose
    errors), :mod:`.engine_lm` (options, scratch, the step, one start's iterations and its
    polish), :mod:`.engine_search` (the restart driver, the stop rules and the entry kernels
    ``solve_first``, ``solve_one`` and ``solve_many``) and this module (:class:`CompiledLM`,
    the Python side; the public kernel names are re-exported here). numba's ``cache=True``
    keys a cached kernel on its own file only, so a caller compiled with a callee from another
    of these files would load stale machine code after an edit of the callee:
    :mod:`.engine_cache` hashes the three sources at import and clears their cache files when
    the digest changed (see there).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from optframe.seeding import SeedLike

from . import engine_kernels, engine_lm, engine_search
from .engine_cache import guard_kernel_cache

# The kernels, split by responsibility (see "The modules"); this module is the public path of
# their names.
from .engine_kernels import chain_arrays, fk_many, jacobian_many
from .engine_lm import (
    N_OPTIONS,
    O_ALL,
    O_DEADLINE,
    O_FAIL_REPEAT,
    O_FAIL_RTOL,
    O_FLOOR,
    O_KEEP,
    O_LAM0,
    O_LAM_DOWN,
    O_LAM_UP,
    O_MAX_ITER,
    O_MAX_SOL,
    O_MAX_STARTS,
    O_MU_MAX,
    O_PATIENCE,
    O_POLISH_ITER,
    O_POLISH_POS,
    O_POLISH_ROT,
    O_SCREEN,
    O_TOL_POS,
    O_TOL_ROT,
    O_W,
    STATIONARY,
)
from .engine_search import (
    BUDGET,
    COUNT_REACHED,
    DEDUP_TOL,
    SATURATED,
    SOLVED,
    STALL_RULE,
    TIMED_OUT,
    solve_first,
    solve_many,
    solve_one,
)

if TYPE_CHECKING:
    from .arm import Arm

#: The modules whose kernels call each other (and the order numba sees them in).
KERNEL_MODULES = (engine_kernels, engine_lm, engine_search)
# Before any kernel runs (numba loads a cached kernel at its first call): see engine_cache.
guard_kernel_cache(KERNEL_MODULES)

__all__ = [
    "BUDGET",
    "COUNT_REACHED",
    "DEDUP_TOL",
    "KERNEL_MODULES",
    "N_OPTIONS",
    "SATURATED",
    "SOLVED",
    "STALL_RULE",
    "STATIONARY",
    "TIMED_OUT",
    "CompiledLM",
    "Outcome",
    "chain_arrays",
    "fk_many",
    "jacobian_many",
    "seed_int",
    "seed_words",
    "solve_first",
    "solve_many",
    "solve_one",
]


@dataclass
class Outcome:
    """What one solve found: the distinct ``solutions`` with their (position m, angle rad)
    ``errors``, and ``best_q``, the lowest-residual point (the closest pose when nothing
    converged).
    """

    solutions: list[np.ndarray] = field(default_factory=list)
    errors: list[tuple[float, float]] = field(default_factory=list)
    best_q: np.ndarray | None = None
    best_E: float = math.inf
    starts: int = 0
    iterations: int = 0
    evaluations: int = 0
    reason: int = BUDGET

    @property
    def timed_out(self) -> bool:
        return self.reason == TIMED_OUT


def _kernel_array(a: np.ndarray) -> np.ndarray:
    """A writable C-contiguous float64 array (a read-only one, such as ``Target.T``, is another
    numba type: a second compilation of every kernel).
    """
    if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=np.float64, order="C")


def seed_words(seed: SeedLike, k: int) -> np.ndarray:
    """``k`` 64-bit stream seeds: from an integer directly for one solve (cheap), from its
    ``SeedSequence`` for a batch (one word per target), or drawn from a ``Generator``.
    """
    if isinstance(seed, np.random.Generator):
        return seed.integers(0, 2**64, size=k, dtype=np.uint64)
    if k == 1 and isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        return np.array([int(seed) % 2**64], dtype=np.uint64)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return ss.generate_state(k, np.uint64)


def seed_int(seed: SeedLike) -> int:
    """The stream seed of one solve (as :func:`seed_words`) as a Python int holding its 64 bits
    as an int64: the kernel argument cheapest to pass (a numpy scalar costs ~0.5 us more).
    """
    if type(seed) is int and 0 <= seed < 2**63:
        return seed
    word = int(seed_words(seed, 1)[0])
    return word - 2**64 if word >= 2**63 else word


class CompiledLM:
    """The compiled multi-start damped least squares for one arm (see the module docstring).

    Parameters
    ----------
    arm : Arm
    keep, screen : int
        Each group of starts runs the best ``keep`` of ``screen`` uniform samples (``screen <=
        keep``: ``keep`` uniform starts).
    max_iter : int
        Iterations allowed to one start.
    w_rot : float
        Weight of the squared orientation residual (m^2 per rad^2); 0 solves for the position
        only (with ``tol_rot = inf``).
    release_limits : bool
        Revolute joints wrap on ``[-pi, pi)`` instead of being clipped to their limits.
    lam0, lam_down, lam_up, mu_floor, mu_max : float
        Damping: initial factor, factor after an accepted / rejected step, floor added to E,
        and the damping beyond which a start counts as stalled.
    fail_repeat, fail_rtol : int, float
        The stall rule (0: off).
    patience : int
        The saturation rule of an all-solutions search.
    polish : float
        Errors (m and rad) to which a converged start is driven.
    """

    def __init__(
        self,
        arm: Arm,
        *,
        keep: int = 4,
        screen: int = 8,
        max_iter: int = 15,
        w_rot: float = 0.2,
        release_limits: bool = False,
        lam0: float = 0.05,
        lam_down: float = 0.25,
        lam_up: float = 8.0,
        mu_floor: float = 1e-6,
        mu_max: float = 1e4,
        fail_repeat: int = 20,
        fail_rtol: float = 0.01,
        patience: int = 200,
        polish: float = 1e-10,
    ):
        if keep < 1 or max_iter < 1:
            raise ValueError(f"keep and max_iter must be positive, got keep={keep!r}, max_iter={max_iter!r}")
        if not (w_rot >= 0 and math.isfinite(w_rot)):  # 0: position only
            raise ValueError(f"w_rot must be a finite non-negative weight, got {w_rot!r}")
        self.arm, self.n = arm, arm.n
        self.keep, self.screen, self.max_iter = int(keep), int(screen), int(max_iter)
        self.batch = self.keep
        self.w_rot, self.release = float(w_rot), bool(release_limits)
        self.lower, self.upper = arm.lower.copy(), arm.upper.copy()
        # Released revolute joints and unlimited ones (URDF continuous joints) wrap on [-pi, pi).
        self.periodic = arm.revolute & (self.release | (np.isneginf(arm.lower) & np.isposinf(arm.upper)))
        self.lower[self.periodic], self.upper[self.periodic] = -math.pi, math.pi
        lo, hi = (arm.released() if self.release else arm).sample_box()
        pri = arm.prismatic
        lo[pri], hi[pri] = np.maximum(lo[pri], self.lower[pri]), np.minimum(hi[pri], self.upper[pri])
        self._sample_lo, self._sample_span = lo, hi - lo
        self.K = chain_arrays(arm)
        # The limits in one array (one argument to pass): lower, upper, periodic (1/0), sampling low and span.
        self.lim = np.array([self.lower, self.upper, self.periodic, lo, hi - lo], dtype=float)
        opt = np.zeros(N_OPTIONS)
        opt[[O_W, O_LAM0, O_LAM_DOWN, O_LAM_UP, O_FLOOR, O_MU_MAX, O_MAX_ITER, O_SCREEN, O_KEEP]] = (
            w_rot,
            lam0,
            lam_down,
            lam_up,
            mu_floor,
            mu_max,
            max_iter,
            screen,
            keep,
        )
        opt[[O_FAIL_REPEAT, O_FAIL_RTOL, O_PATIENCE, O_POLISH_POS, O_POLISH_ROT, O_POLISH_ITER]] = (
            fail_repeat,
            fail_rtol,
            patience,
            polish,
            polish,
            25,
        )
        self._opt = opt

    @property
    def sample_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, span)`` of the box random starts are drawn from."""
        return self._sample_lo.copy(), self._sample_span.copy()

    def options(
        self,
        *,
        tol_pos: float,
        tol_rot: float,
        max_starts: int,
        all_solutions: bool = False,
        max_solutions: int | None = None,
        deadline: float = math.inf,
        screen: int | None = None,
        polish: float | None = None,
    ) -> np.ndarray:
        """The option vector of one call."""
        opt: np.ndarray = self._opt.copy()
        opt[O_TOL_POS], opt[O_TOL_ROT], opt[O_MAX_STARTS] = tol_pos, tol_rot, max_starts
        opt[O_ALL] = 1.0 if all_solutions else 0.0
        opt[O_MAX_SOL] = 0 if max_solutions is None else max_solutions
        opt[O_DEADLINE] = deadline
        if screen is not None:
            opt[O_SCREEN] = screen
        if polish is not None:
            opt[O_POLISH_POS] = opt[O_POLISH_ROT] = polish
        if self.w_rot == 0.0:
            opt[O_POLISH_ROT] = math.inf
        return opt

    def _x0(self, x0: Any) -> np.ndarray:
        if x0 is None:
            return np.full(self.n, np.nan)
        x = np.array(x0, dtype=float).reshape(-1)
        if x.shape != (self.n,) or not np.isfinite(x).all():
            raise ValueError(f"x0 must be {self.n} finite joint values, got {x.tolist()}")
        return x

    def solve(
        self,
        Td: np.ndarray,
        seed: SeedLike,
        *,
        tol_pos: float = 1e-6,
        tol_rot: float = 1e-6,
        max_starts: int = 400,
        all_solutions: bool = False,
        max_solutions: int | None = None,
        max_time: float | None = None,
        x0: Any = None,
    ) -> Outcome:
        """Solve one pose ``Td (4, 4)``: the first solution, or all of them (``all_solutions``:
        stopped by ``max_solutions``, the saturation rule or ``max_starts``).
        """
        deadline = math.inf if max_time is None else time.perf_counter() + max_time
        opt = self.options(
            tol_pos=tol_pos,
            tol_rot=tol_rot,
            max_starts=max_starts,
            all_solutions=all_solutions,
            max_solutions=max_solutions,
            deadline=deadline,
            screen=0 if all_solutions else None,
        )  # diverse starts find more basins
        cap = (max_solutions or 64) if all_solutions else 1
        sols, errs, best, st = solve_one(
            self.K, self.lim, opt, _kernel_array(Td), seed_words(seed, 1)[0], self._x0(x0), cap
        )
        out = Outcome(
            solutions=list(sols),
            errors=[(float(a), float(b)) for a, b in errs],
            best_q=best,
            best_E=float(st[4]),
            starts=int(st[1]),
            iterations=int(st[2]),
            reason=int(st[3]),
        )
        out.evaluations = out.iterations + (out.starts // max(self.keep, 1)) * (
            self.screen if self.screen > self.keep and not all_solutions else 0
        )
        return out

    def first(self, Td: np.ndarray, seed: SeedLike, opt: np.ndarray, canon: bool) -> np.ndarray:
        """:func:`solve_first` for a pose array ``Td (4, 4)`` and a prepared option vector."""
        out = np.empty(self.n + 7)  # (filled by the kernel: cheaper than a returned array)
        # (_kernel_array and seed_int inline for their common cases: the per-call cost is the floor here)
        if not (Td.dtype == np.float64 and Td.flags.c_contiguous and Td.flags.writeable):
            Td = _kernel_array(Td)
        word = seed if type(seed) is int and 0 <= seed < 2**63 else seed_int(seed)
        solve_first(self.K, self.lim, opt, Td, word, canon, out)
        return out

    def solve_many(
        self, Td: np.ndarray, seed: SeedLike, *, tol_pos: float = 1e-6, tol_rot: float = 1e-6, max_starts: int = 400
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """First solutions of ``Td (k, 4, 4)`` on all numba threads: ``(Q (k, n), errors (k, 2)
        from the engine (nan where nothing converged), stats (k, 5))``.
        """
        k = Td.shape[0]
        opt = self.options(tol_pos=tol_pos, tol_rot=tol_rot, max_starts=max_starts)
        Q, errs, stats = np.empty((k, self.n)), np.empty((k, 2)), np.empty((k, 5))
        solve_many(
            self.K, self.lim, opt, _kernel_array(Td), seed_words(seed, k), np.full((k, self.n), np.nan), Q, errs, stats
        )
        return Q, errs, stats
