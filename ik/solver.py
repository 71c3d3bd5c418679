"""The default method's single-pose path: :class:`IKSolver` (repeated solves for one arm on the
compiled engine, first or all solutions), the limit and wrap helpers and the solver cache.
"""

from __future__ import annotations

import math
import time
import weakref
from typing import Any

import numpy as np

from optframe.seeding import SeedLike

from .arm import TWO_PI, Arm, wrap_angle
from .catalog import get_robot
from .engine import STALL_RULE, CompiledLM, Outcome
from .objective import TOL_POS, TOL_ROT
from .solve_result import (
    DEDUP_TOL,
    DEFAULT_STARTS,
    POLISH_TOL,
    IKResult,
    IKSolution,
    check_count,
    check_finite_solutions,
    check_tolerance,
    within_arm_limits,
)
from .targets import Target, as_target, rotation_angle


class IKSolver:
    """Repeated solves for one arm with the default method (arrays preallocated once).

    Not thread-safe (the preallocated arrays are shared by its solves): use one per thread.
    :func:`solve_ik` keeps one per arm and option set.

    Parameters
    ----------
    arm : Arm or str
    release_limits : bool
        Revolute joints free (wrapped to ``[-pi, pi)``); prismatic joints keep their limits.
    tol_pos, tol_rot : float
        Success tolerances (m, rad).
    restarts : int
        Starts allowed to one solve.
    batch, screen, max_iter, w_rot
        Options of :class:`~optframe.ik.engine.CompiledLM`: each group of starts runs
        the best ``batch`` of ``screen`` uniform samples (``w_rot`` in m^2 per rad^2, tuned on
        the PUMA 560 and fine for the whole catalog).
    position_only : bool
        Reach the target position with any orientation (``w_rot = 0``, no angle tolerance).
    patience : int
        The saturation rule of an all-solutions search (see :mod:`.engine`): stop after this
        many consecutive starts without a new solution.
    fail_repeat : int
        The stall rule (see :mod:`.engine`): stop as unreachable once this many stalled starts
        ended at the lowest residual (0: run every start).
    """

    def __init__(
        self,
        arm: Arm | str,
        *,
        release_limits: bool = False,
        tol_pos: float = TOL_POS,
        tol_rot: float = TOL_ROT,
        restarts: int = DEFAULT_STARTS,
        batch: int = 4,
        screen: int = 8,
        max_iter: int = 15,
        w_rot: float = 0.2,
        patience: int = 200,
        fail_repeat: int = 20,
        position_only: bool = False,
    ):
        self.arm = get_robot(arm)
        self.release_limits = bool(release_limits)
        self.position_only = bool(position_only)
        if self.position_only:
            w_rot, tol_rot = 0.0, math.inf
        else:
            tol_rot = check_tolerance("tol_rot", tol_rot, "rad", upper=math.pi)
        self.tol_pos, self.tol_rot = check_tolerance("tol_pos", tol_pos, "m"), float(tol_rot)
        self.restarts = check_count("restarts", restarts)
        batch, max_iter = check_count("batch", batch, 4096), check_count("max_iter", max_iter, 10**6)
        patience = check_count("patience", patience, 10**6)
        if isinstance(fail_repeat, bool) or not isinstance(fail_repeat, (int, np.integer)) or not 0 <= fail_repeat:
            raise ValueError(f"fail_repeat must be a whole number >= 0, got {fail_repeat!r}")
        if isinstance(screen, bool) or not isinstance(screen, (int, np.integer)) or not 0 <= screen <= 10**6:
            raise ValueError(f"screen must be a whole number from 0 to 1e+06, got {screen!r}")
        self.engine = CompiledLM(
            self.arm,
            keep=batch,
            screen=screen,
            max_iter=max_iter,
            w_rot=w_rot,
            release_limits=release_limits,
            patience=patience,
            fail_repeat=int(fail_repeat),
            polish=POLISH_TOL,
        )
        self.lower, self.upper = self.engine.lower, self.engine.upper
        # Some revolute joint spans more than a turn (or wraps): results get canonical angles.
        self._wide = bool(np.any(self.arm.revolute & ~(self.upper - self.lower < TWO_PI)))
        self._released: CompiledLM | None = None
        self._opt_first = self.engine.options(tol_pos=self.tol_pos, tol_rot=self.tol_rot, max_starts=self.restarts)

    def solve(
        self,
        target: Any,
        *,
        seed: SeedLike = None,
        all_solutions: bool = False,
        x0: Any = None,
        max_time: float | None = None,
    ) -> IKResult:
        """Solve one target (see :func:`solve_ik`)."""
        t0 = time.perf_counter()
        if (
            type(target) is np.ndarray
            and target.shape == (4, 4)
            and not all_solutions
            and x0 is None
            and max_time is None
        ):
            res = self._solve_fast(target, seed, t0)
            if res is not None:
                return res
        target = as_target(target, self.arm)
        if all_solutions:
            check_finite_solutions(self.arm, self.position_only)
            return self._solve_all(target, seed, x0, max_time, t0)
        out = self.engine.solve(
            target.T,
            seed,
            tol_pos=self.tol_pos,
            tol_rot=self.tol_rot,
            max_starts=self.restarts,
            x0=x0,
            max_time=max_time,
        )
        if out.solutions:
            return self._solved(target, out, t0)
        return self._result(target, [], out.best_q, out, t0, "auto")

    def _solve_fast(self, T: np.ndarray, seed: SeedLike, t0: float) -> IKResult | None:
        """The default single solve of a pose array in one kernel call (the engine's own
        errors of the configuration, its FK tested against the arm's); None when ``T`` is
        not an exact rigid transform (then validated, and projected or refused, the slow way).
        """
        out = self.engine.first(T, seed, self._opt_first, self._wide)
        n = self.arm.n
        v = out.tolist()  # (Python floats: cheaper to read than numpy scalars)
        if v[n + 6] == 0.0:
            return None
        q = out[:n]
        pos, rot, inside, starts, iterations = v[n], v[n + 1], v[n + 5] == 1.0, int(v[n + 2]), int(v[n + 3])
        target = Target(T.copy())
        if math.isnan(pos):  # nothing converged: the closest pose, judged by the numpy FK
            stats = Outcome(starts=starts, iterations=iterations, reason=int(v[n + 4]))
            stats.evaluations = stats.iterations
            return self._result(target, [], q, stats, t0, "auto")
        physical = bool(within_arm_limits(self.arm, q)[0]) if self.release_limits else inside
        success = pos <= self.tol_pos and rot <= self.tol_rot and inside
        sol = IKSolution(q, pos, rot, inside, physical, success)
        # Positional (the field order of IKResult): a call with 17 keywords costs ~2 us more.
        return IKResult(
            success,
            q,
            pos,
            rot,
            inside,
            "solved" if success else "converged outside the limits",
            "auto",
            time.perf_counter() - t0,
            starts,
            iterations,
            iterations,
            self.arm.name,
            target,
            self.tol_pos,
            self.tol_rot,
            [sol] if success else [],
            sol,
        )

    def _solved(self, target: Target, out: Any, t0: float) -> IKResult:
        """The result of a converged single solve, from the engine's own errors of the
        configuration (its FK is the one the tests check against composed DH matrices).
        """
        q = out.solutions[0]
        if self._wide:
            q = canonical(self.arm, q[None, :], self.lower, self.upper)[0]
        pos, rot = out.errors[0]
        inside = bool(np.all((q >= self.lower) & (q <= self.upper)))
        physical = bool(within_arm_limits(self.arm, q)[0]) if self.release_limits else inside
        sol = IKSolution(q, pos, rot, inside, physical, pos <= self.tol_pos and rot <= self.tol_rot and inside)
        return IKResult(
            success=sol.success,
            q=q,
            position_error=pos,
            rotation_error=rot,
            inside_limits=inside,
            message="solved" if sol.success else "converged outside the limits",
            method="auto",
            time=time.perf_counter() - t0,
            starts=out.starts,
            iterations=out.iterations,
            evaluations=out.evaluations,
            arm=self.arm.name,
            target=target,
            tol_pos=self.tol_pos,
            tol_rot=self.tol_rot,
            solutions=[sol] if sol.success else [],
            best=sol,
        )

    def _solve_all(self, target: Target, seed: SeedLike, x0: Any, max_time: float | None, t0: float) -> IKResult:
        """Every distinct solution, stopped by the arm's known count, the saturation rule or
        the start budget (see :mod:`.engine`).
        """
        limit = None if self.position_only else self.arm.max_solutions  # (the catalog's count is for full poses)
        engine = self.engine
        if limit is not None and not self.release_limits:
            # The solutions inside the limits are those of the released arm that have a
            # representative (q + 2 pi k) inside them: the released search, which stops at
            # the known count, finds them all without starts wasted against the limits.
            if self._released is None:
                e = self.engine
                self._released = CompiledLM(
                    self.arm,
                    keep=e.keep,
                    screen=e.screen,
                    max_iter=e.max_iter,
                    w_rot=e.w_rot,
                    release_limits=True,
                    polish=POLISH_TOL,
                )
            engine = self._released
        out = engine.solve(
            target.T,
            seed,
            tol_pos=self.tol_pos,
            tol_rot=self.tol_rot,
            max_starts=self.restarts,
            all_solutions=True,
            max_solutions=limit,
            x0=x0,
            max_time=max_time,
        )
        found = out.solutions
        if engine is not self.engine:
            found = [r for r in (into_limits(self.arm, q, self.lower, self.upper) for q in found) if r is not None]
            if out.best_q is not None:
                out.best_q = into_limits(self.arm, out.best_q, self.lower, self.upper, clip=True)
        best = found[0] if found else out.best_q
        return self._result(target, found, best, out, t0, "auto")

    def error_key(self, position: float, rotation: float) -> float:
        """How close a pose is, to rank failed attempts: the position error plus the angle,
        unless there is no angle tolerance (position-only IK).
        """
        return position + (0.0 if self.position_only else rotation)

    def _result(
        self, target: Target, solutions: list[np.ndarray], q: np.ndarray | None, out: Any, t0: float, method: str
    ) -> IKResult:
        sols = self.describe(target, solutions)
        sols.sort(key=lambda s: (not s.success, self.error_key(s.position_error, s.rotation_error)))
        if sols:
            main = sols[0]
        elif q is not None:
            main = self.describe(target, [q])[0]
        else:
            main = None
        success = bool(main is not None and main.success)
        if success:
            message = f"{len(sols)} distinct solution(s)" if len(sols) > 1 else "solved"
        elif main is None:
            message = "no configuration evaluated"
        else:
            within = f"{self.tol_pos:g} m" + (" (position only)" if self.position_only else f" / {self.tol_rot:g} rad")
            rule = (
                " (stall rule: the same closest pose, see optframe.ik.engine)"
                if getattr(out, "reason", None) == STALL_RULE
                else ""
            )
            message = (
                f"no configuration within {within} found in {out.starts} starts"
                f"{' (time limit)' if getattr(out, 'timed_out', False) else rule}; closest pose: position error "
                f"{main.position_error:.3g} m, angle {main.rotation_error:.3g} rad"
            )
        return IKResult(
            success=success,
            q=None if main is None else main.q,
            position_error=math.nan if main is None else main.position_error,
            rotation_error=math.nan if main is None else main.rotation_error,
            inside_limits=bool(main is not None and main.inside_limits),
            message=message,
            method=method,
            time=time.perf_counter() - t0,
            starts=out.starts,
            iterations=out.iterations,
            evaluations=out.evaluations,
            arm=self.arm.name,
            target=target,
            tol_pos=self.tol_pos,
            tol_rot=self.tol_rot,
            solutions=[s for s in sols if s.success],
            best=main,
        )

    def describe(self, target: Target, Q: list[np.ndarray]) -> list[IKSolution]:
        """True errors of configurations (an independent forward-kinematics pass)."""
        if not Q:
            return []
        X = canonical(self.arm, np.array(Q, dtype=float), self.lower, self.upper)
        T = self.arm.fk(X)
        pos = np.linalg.norm(T[:, :3, 3] - target.T[:3, 3], axis=1)
        rot = rotation_angle(target.T[:3, :3], T[:, :3, :3])
        inside = np.all((X >= self.lower) & (X <= self.upper), axis=1)
        physical = within_arm_limits(self.arm, X)
        return [
            IKSolution(
                X[i],
                float(pos[i]),
                float(rot[i]),
                bool(inside[i]),
                bool(physical[i]),
                bool(pos[i] <= self.tol_pos and rot[i] <= self.tol_rot and inside[i]),
            )
            for i in range(len(X))
        ]


def canonical(arm: Arm, X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Each revolute angle replaced by its representative in ``[-pi, pi)`` when that is inside
    ``[lower, upper]`` (e.g. -320 deg becomes 40 deg on a +-360 deg joint).
    """
    W = arm.wrap(X)
    keep = arm.revolute & (W >= lower) & (W <= upper)
    return np.where(keep, W, X)


def into_limits(arm: Arm, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, clip: bool = False) -> np.ndarray | None:
    """``q`` with each revolute angle moved by whole turns into ``[lower, upper]``; None if
    some joint has no such representative (``clip``: clipped to the limits instead).
    """
    q = np.array(q, dtype=float)
    for i in range(arm.n):
        if lower[i] <= q[i] <= upper[i]:
            continue
        if arm.revolute[i] and math.isfinite(lower[i]):
            v = q[i] + TWO_PI * math.ceil((lower[i] - q[i]) / TWO_PI)
            if v <= upper[i]:
                q[i] = v
                continue
        if not clip:
            return None
        q[i] = min(max(q[i], lower[i]), upper[i])
    return q


def same_solution(arm: Arm, a: np.ndarray, b: np.ndarray, tol: float = DEDUP_TOL) -> bool:
    """Whether two configurations are one solution (revolute differences wrapped)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[arm.revolute] = wrap_angle(d[arm.revolute])
    return bool(np.max(np.abs(d)) <= tol)


#: The cached solvers of each arm, on the arm itself (``arm.__dict__``): a solver holds its arm,
#: so a WeakKeyDictionary keyed by the arm would keep every arm alive; as an attribute, arm and
#: solvers form one cycle that the garbage collector frees with the arm.
_SOLVERS_ATTR = "_ik_solvers"


#: The solver-cache keys of solve_ik's default options (what ``_solver`` builds for them).
_DEFAULT_KEYS = {
    r: (
        ("release_limits", r),
        ("tol_pos", TOL_POS),
        ("tol_rot", TOL_ROT),
        ("restarts", DEFAULT_STARTS),
        ("position_only", False),
    )
    for r in (False, True)
}


#: The default-option solver of an arm by ``(id(arm), release_limits)``, weakly held (the
#: solvers live on their arm): the fast path's lookup, as a WeakKeyDictionary lookup and a
#: nested-tuple key cost ~1 us per call. ``solver.arm is arm`` guards against a reused id.
_default_solvers: dict[tuple[int, bool], weakref.ref[IKSolver]] = {}


def default_solver(arm: Arm, release_limits: bool) -> IKSolver | None:
    """The cached solver of ``arm`` with solve_ik's default options, if one was built."""
    ref = _default_solvers.get((id(arm), release_limits))
    solver = None if ref is None else ref()
    return solver if solver is not None and solver.arm is arm else None


def _forget(key: tuple[int, bool]) -> Any:
    """The callback dropping a dead solver's entry of ``_default_solvers`` (not a newer one)."""
    return lambda ref: _default_solvers.pop(key) if _default_solvers.get(key) is ref else None


def _solver(arm: Arm, **options: Any) -> IKSolver:
    """A cached :class:`IKSolver` for ``arm`` and these options (saves the setup per call)."""
    per_arm: dict[tuple[tuple[str, Any], ...], IKSolver] | None = arm.__dict__.get(_SOLVERS_ATTR)
    if per_arm is None:
        per_arm = arm.__dict__.setdefault(_SOLVERS_ATTR, {})
    key = tuple(options.items())  # (always passed in the same order)
    if key not in per_arm:
        per_arm[key] = solver = IKSolver(arm, **options)
        for release, default in _DEFAULT_KEYS.items():
            if key == default:
                k = (id(arm), release)
                _default_solvers[k] = weakref.ref(solver, _forget(k))
    return per_arm[key]
