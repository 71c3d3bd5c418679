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
import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optframe.chain import as_chain
from optframe.result import Stopping
from optframe.seeding import SeedLike, make_rng

from .arm import TWO_PI, Arm, wrap_angle
from .catalog import get_robot
from .engine import STALL_RULE, CompiledLM, Outcome
from .objective import TOL_POS, TOL_ROT, IKProblem, OrientationMode, PoseError, PositionMode
from .targets import Target, as_target, rotation_angle

#: The default method: the compiled multi-start Levenberg-Marquardt of :mod:`.engine`.
DEFAULT_METHOD = "auto"
#: Starts allowed to one solve by the default method (and chain runs for other methods: 20).
DEFAULT_STARTS = 400
DEFAULT_CHAIN_RESTARTS = 20
#: Solutions closer than this (max |wrapped joint difference|, rad or m) are one solution.
DEDUP_TOL = 1e-4
#: Precision (m and rad) to which the default method drives each solution it returns.
POLISH_TOL = 1e-10


@dataclass
class IKSolution:
    """One configuration with its true errors.

    ``inside_limits``: inside the bounds of the solve (the joint limits, or the periodic box
    when they were released); ``within_arm_limits``: inside the arm's physical limits, revolute
    joints taken modulo 2 pi.
    """

    q: np.ndarray
    position_error: float
    rotation_error: float
    inside_limits: bool
    within_arm_limits: bool
    success: bool

    @property
    def q_deg(self) -> np.ndarray:
        return np.degrees(self.q)


@dataclass
class IKResult:
    """The outcome of :func:`solve_ik`.

    ``q`` and the errors are those of the solution (success) or of the closest pose found
    (failure); ``best`` is that configuration as an :class:`IKSolution`. ``solutions`` lists
    every distinct solution found (all of them with ``all_solutions=True``; otherwise the one
    returned), best first.
    """

    success: bool
    q: np.ndarray | None
    position_error: float
    rotation_error: float
    inside_limits: bool
    message: str
    method: str
    time: float
    starts: int
    iterations: int
    evaluations: int
    arm: str
    target: Target
    tol_pos: float
    tol_rot: float
    solutions: list[IKSolution] = field(default_factory=list)
    best: IKSolution | None = None

    @property
    def q_deg(self) -> np.ndarray | None:
        return None if self.q is None else np.degrees(self.q)

    def __str__(self) -> str:
        head = (f"{self.arm}: {'success' if self.success else 'FAILURE'} ({self.method}, {self.starts} starts, "
                f"{self.time * 1e3:.3g} ms) - {self.message}")
        rows = self.solutions or ([] if self.best is None else [self.best])
        return "\n".join([head] + [format_solution(i + 1, s) for i, s in enumerate(rows)])


def format_solution(number: int, s: IKSolution) -> str:
    angles = " ".join(f"{v:10.4f}" for v in s.q_deg)
    # With released limits the problem's bounds are wider than the arm's joint limits: say both.
    limits = "inside the bounds" if s.inside_limits else "OUTSIDE the bounds"
    arm_limits = "" if s.within_arm_limits == s.inside_limits else (
        " and the arm's joint limits" if s.within_arm_limits else " but outside the arm's joint limits")
    return (f"{number:3d}  [{angles}] deg  pos err {s.position_error:.2e} m  rot err {s.rotation_error:.2e} rad  "
            f"{limits}{arm_limits}")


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
        Options of :class:`~optframe.problems.ik.engine.CompiledLM`: each group of starts runs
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

    def __init__(self, arm: Arm | str, *, release_limits: bool = False, tol_pos: float = TOL_POS,
                 tol_rot: float = TOL_ROT, restarts: int = DEFAULT_STARTS, batch: int = 4, screen: int = 8,
                 max_iter: int = 15, w_rot: float = 0.2, patience: int = 200, fail_repeat: int = 10,
                 position_only: bool = False):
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
        self.engine = CompiledLM(self.arm, keep=batch, screen=screen, max_iter=max_iter, w_rot=w_rot,
                                 release_limits=release_limits, patience=patience, fail_repeat=int(fail_repeat),
                                 polish=POLISH_TOL)
        self.lower, self.upper = self.engine.lower, self.engine.upper
        # Some revolute joint spans more than a turn (or wraps): results get canonical angles.
        self._wide = bool(np.any(self.arm.revolute & ~(self.upper - self.lower < TWO_PI)))
        self._released: CompiledLM | None = None
        self._opt_first = self.engine.options(tol_pos=self.tol_pos, tol_rot=self.tol_rot, max_starts=self.restarts)

    def solve(self, target: Any, *, seed: SeedLike = None, all_solutions: bool = False, x0: Any = None,
              max_time: float | None = None) -> IKResult:
        """Solve one target (see :func:`solve_ik`)."""
        t0 = time.perf_counter()
        if (type(target) is np.ndarray and target.shape == (4, 4) and not all_solutions and x0 is None
                and max_time is None):
            res = self._solve_fast(target, seed, t0)
            if res is not None:
                return res
        target = as_target(target, self.arm)
        if all_solutions:
            check_finite_solutions(self.arm, self.position_only)
            return self._solve_all(target, seed, x0, max_time, t0)
        out = self.engine.solve(target.T, seed, tol_pos=self.tol_pos, tol_rot=self.tol_rot, max_starts=self.restarts,
                                x0=x0, max_time=max_time)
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
        if out[n + 6] == 0.0:
            return None
        q = out[:n]
        pos, rot, inside = float(out[n]), float(out[n + 1]), bool(out[n + 5])
        target = Target(T.copy())
        if math.isnan(pos):  # nothing converged: the closest pose, judged by the numpy FK
            stats = Outcome(starts=int(out[n + 2]), iterations=int(out[n + 3]), reason=int(out[n + 4]))
            stats.evaluations = stats.iterations
            return self._result(target, [], q, stats, t0, "auto")
        physical = bool(within_arm_limits(self.arm, q)[0]) if self.release_limits else inside
        success = pos <= self.tol_pos and rot <= self.tol_rot and inside
        sol = IKSolution(q, pos, rot, inside, physical, success)
        return IKResult(
            success=success, q=q, position_error=pos, rotation_error=rot, inside_limits=inside,
            message="solved" if success else "converged outside the limits", method="auto",
            time=time.perf_counter() - t0, starts=int(out[n + 2]), iterations=int(out[n + 3]),
            evaluations=int(out[n + 3]), arm=self.arm.name, target=target, tol_pos=self.tol_pos,
            tol_rot=self.tol_rot, solutions=[sol] if success else [], best=sol,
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
            success=sol.success, q=q, position_error=pos, rotation_error=rot, inside_limits=inside,
            message="solved" if sol.success else "converged outside the limits", method="auto",
            time=time.perf_counter() - t0, starts=out.starts, iterations=out.iterations, evaluations=out.evaluations,
            arm=self.arm.name, target=target, tol_pos=self.tol_pos, tol_rot=self.tol_rot,
            solutions=[sol] if sol.success else [], best=sol,
        )

    def _solve_all(self, target: Target, seed: SeedLike, x0: Any, max_time: float | None,
                   t0: float) -> IKResult:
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
                self._released = CompiledLM(self.arm, keep=e.keep, screen=e.screen, max_iter=e.max_iter,
                                            w_rot=e.w_rot, release_limits=True, polish=POLISH_TOL)
            engine = self._released
        out = engine.solve(target.T, seed, tol_pos=self.tol_pos, tol_rot=self.tol_rot, max_starts=self.restarts,
                           all_solutions=True, max_solutions=limit, x0=x0, max_time=max_time)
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

    def _result(self, target: Target, solutions: list[np.ndarray], q: np.ndarray | None, out: Any, t0: float,
                method: str) -> IKResult:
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
            rule = " (stall rule: the same closest pose, see optframe.problems.ik.engine)" if getattr(
                out, "reason", None) == STALL_RULE else ""
            message = (f"no configuration within {within} found in {out.starts} starts"
                       f"{' (time limit)' if getattr(out, 'timed_out', False) else rule}; closest pose: position error "
                       f"{main.position_error:.3g} m, angle {main.rotation_error:.3g} rad")
        return IKResult(
            success=success, q=None if main is None else main.q,
            position_error=math.nan if main is None else main.position_error,
            rotation_error=math.nan if main is None else main.rotation_error,
            inside_limits=bool(main is not None and main.inside_limits), message=message, method=method,
            time=time.perf_counter() - t0, starts=out.starts, iterations=out.iterations, evaluations=out.evaluations,
            arm=self.arm.name, target=target, tol_pos=self.tol_pos, tol_rot=self.tol_rot,
            solutions=[s for s in sols if s.success], best=main,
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
        return [IKSolution(X[i], float(pos[i]), float(rot[i]), bool(inside[i]), bool(physical[i]),
                           bool(pos[i] <= self.tol_pos and rot[i] <= self.tol_rot and inside[i]))
                for i in range(len(X))]


def canonical(arm: Arm, X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Each revolute angle replaced by its representative in ``[-pi, pi)`` when that is inside
    ``[lower, upper]`` (e.g. -320 deg becomes 40 deg on a +-360 deg joint).
    """
    W = arm.wrap(X)
    keep = arm.revolute & (W >= lower) & (W <= upper)
    return np.where(keep, W, X)


def into_limits(arm: Arm, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                clip: bool = False) -> np.ndarray | None:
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


def within_arm_limits(arm: Arm, X: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Inside the arm's limits (``tol`` of slack), a revolute joint counting as inside if some
    ``q + 2 pi k`` is.
    """
    X = np.atleast_2d(X)
    lo, hi = arm.lower, arm.upper
    direct = (X >= lo - tol) & (X <= hi + tol)
    with np.errstate(invalid="ignore"):  # unlimited joints (lo = -inf) give nan here, unused below
        shifted = lo + np.mod(X - lo + tol, TWO_PI) - tol  # the smallest representative >= lo - tol
    modular = np.where(np.isfinite(lo), shifted <= hi + tol, True)
    return np.all(direct | (arm.revolute & modular), axis=1)


_solvers: weakref.WeakKeyDictionary[Arm, dict[tuple, IKSolver]] = weakref.WeakKeyDictionary()


#: The solver-cache keys of solve_ik's default options (what ``_solver`` builds for them).
_DEFAULT_KEYS = {r: (("release_limits", r), ("tol_pos", TOL_POS), ("tol_rot", TOL_ROT), ("restarts", DEFAULT_STARTS),
                     ("position_only", False)) for r in (False, True)}


def _solver(arm: Arm, **options: Any) -> IKSolver:
    """A cached :class:`IKSolver` for ``arm`` and these options (saves the setup per call)."""
    per_arm = _solvers.get(arm)
    if per_arm is None:
        per_arm = _solvers.setdefault(arm, {})
    key = tuple(options.items())  # (always passed in the same order)
    if key not in per_arm:
        per_arm[key] = IKSolver(arm, **options)
    return per_arm[key]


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
        Or a ``(k, 4, 4)`` array of many targets: see :func:`solve_ik_batch` (the result is
        then an :class:`IKBatchResult`).
    method : str
        ``"auto"`` (default): the compiled multi-start Levenberg-Marquardt of
        :mod:`~optframe.problems.ik.engine`. ``"analytic"``: every closed-form solution from
        EAIK (optional ``[ik]`` extra; standard-DH revolute arms it decomposes, e.g. PUMA 560,
        UR5), each re-checked by the arm's FK (see :mod:`.analytic`). Any other value is an optframe spec (``"lm"``,
        ``"em>lm"``, ``"em-mdfp-ik"``, ``"ccd"``, ...) run on an
        :class:`~optframe.problems.ik.objective.IKProblem` through the evaluator, restarted from
        new random points (local first stage) or new seeds (global first stage).
    seed : int, SeedSequence or Generator, optional
    tol_pos, tol_rot : float
        Success tolerances: position error (m) and orientation angle (rad), finite and
        positive (``tol_rot`` at most pi).
    restarts : int, optional
        Starts (``"auto"``; default 400) or chain runs (other methods; default 20), from 1 to
        ``MAX_RESTARTS``; never more are used (fewer than 8 shrink the default method's batch).
    all_solutions : bool
        Keep going after the first solution and return every distinct one (distinct after
        wrapping revolute angles), each with its errors. Only for arms with finitely many
        solutions: at most 6 joints (3 with ``position_only``); a redundant arm (iiwa14,
        Panda) is refused, as its solutions form a continuum.
    release_limits : bool
        Ignore the revolute joint limits (angles wrapped to ``[-pi, pi)``).
    x0 : array_like, optional
        A first start.
    max_time : float, optional
        Wall-time limit (s), positive.
    max_evals : int
        Evaluation budget of one chain run (other methods), at least 1.
    orientation, position, w_rot
        The objective of other methods (see :class:`IKProblem`); default the well-conditioned
        ``"frame"`` orientation term, ``orientation="paper"`` for the paper's Eq. 2.
    position_only : bool
        Reach the target's position with any orientation: no orientation term, ``tol_rot``
        ignored (the angle is still reported). With ``all_solutions`` only for arms of at most
        3 joints: a longer arm reaches a point in a continuum of configurations.

    Raises
    ------
    ValueError
        For a tolerance, count or time that is not finite and positive (named in the message),
        and for ``all_solutions`` on a redundant arm.
    """
    if (type(target) is np.ndarray and target.shape == (4, 4) and method == DEFAULT_METHOD and restarts is None
            and tol_pos == TOL_POS and tol_rot == TOL_ROT and not (all_solutions or position_only)
            and max_time is None and x0 is None and max_evals == 20_000 and isinstance(arm, Arm)):
        # The common call (one pose array, default options): straight to the cached solver,
        # whose options are the validated defaults (the per-call cost is the floor here).
        per_arm = _solvers.get(arm)
        solver = None if per_arm is None else per_arm.get(_DEFAULT_KEYS[bool(release_limits)])
        if solver is not None:
            res = solver._solve_fast(target, seed, time.perf_counter())
            if res is not None:
                return res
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
    if isinstance(target, np.ndarray) and target.ndim == 3:
        if method != DEFAULT_METHOD or all_solutions or x0 is not None or max_time is not None:
            raise ValueError("many targets (a (k, 4, 4) array) are solved by method='auto' for one solution each, "
                             "without all_solutions, x0 or max_time")
        return solve_ik_batch(arm, target, seed=seed, tol_pos=tol_pos, tol_rot=tol_rot, restarts=restarts,
                              release_limits=release_limits, position_only=position_only)
    if method == "analytic":
        return _solve_analytic(arm, target, tol_pos, tol_rot, release_limits)
    if all_solutions:
        check_finite_solutions(arm, position_only)
    if method == DEFAULT_METHOD:
        solver = _solver(arm, release_limits=release_limits, tol_pos=tol_pos, tol_rot=tol_rot,
                         restarts=DEFAULT_STARTS if restarts is None else int(restarts), position_only=position_only)
        return solver.solve(target, seed=seed, all_solutions=all_solutions, x0=x0, max_time=max_time)
    return _solve_with_chain(arm, target, method, seed, tol_pos, tol_rot,
                             DEFAULT_CHAIN_RESTARTS if restarts is None else int(restarts), all_solutions,
                             release_limits, x0, max_time, max_evals, orientation, position, w_rot, position_only)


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


#: Largest number of starts or chain runs one solve accepts (beyond it a typo is likelier).
MAX_RESTARTS = 10**6


def check_tolerance(name: str, value: Any, unit: str, upper: float = math.inf) -> float:
    """A finite positive tolerance (at most ``upper``), or a one-line error naming the value."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number ({unit}), got {value!r}") from None
    if isinstance(value, bool) or not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a finite positive number ({unit}), got {value!r}")
    if v > upper:
        hint = (" (every orientation is within pi rad: use position_only for any orientation)"
                if upper == math.pi else "")
        raise ValueError(f"{name} must be at most {upper:g} {unit}, got {value!r}{hint}")
    return v


def check_count(name: str, value: Any, upper: int = MAX_RESTARTS) -> int:
    """An integer in ``[1, upper]``, or a one-line error naming the value."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)) or \
            not float(value).is_integer() or not 1 <= value <= upper:
        raise ValueError(f"{name} must be a whole number from 1 to {upper:g}, got {value!r}")
    return int(value)


def check_finite_solutions(arm: Arm, position_only: bool) -> None:
    """Refuse an all-solutions search where the solutions are a continuum: an arm with more
    joints than the task has dimensions (6 for a pose, 3 for a position) reaches a reachable
    target in a self-motion manifold, so "every distinct solution" has no finite answer and
    any count would only reflect the number of starts.
    """
    task = 3 if position_only else 6
    if arm.n > task:
        what = "position" if position_only else "pose"
        raise ValueError(
            f"all_solutions{' with position_only' if position_only else ''} needs an arm of at most {task} joints: "
            f"{arm.name} has {arm.n}, so a reachable {what} has a continuum of configurations (solve with several "
            f"seeds to sample it)")


def _solve_with_chain(arm: Arm, target: Any, method: str, seed: SeedLike, tol_pos: float, tol_rot: float,
                      restarts: int, all_solutions: bool, release_limits: bool, x0: Any, max_time: float | None,
                      max_evals: int, orientation: OrientationMode, position: PositionMode, w_rot: float,
                      position_only: bool) -> IKResult:
    """Run an optframe chain on the IK problem, restarting until success (or ``restarts`` runs)."""
    t0 = time.perf_counter()
    problem = IKProblem(arm, target, position=position, orientation=orientation, w_rot=w_rot,
                        release_limits=release_limits, tol_pos=tol_pos, tol_rot=tol_rot, position_only=position_only)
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
        start = np.asarray(x0, dtype=float) if (run == 0 and x0 is not None) else (
            lo + rng.random(arm.n) * span if local_first else None)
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


@dataclass
class _ChainStats:
    starts: int = 0
    iterations: int = 0
    evaluations: int = 0
    timed_out: bool = False

    def add(self, res: Any) -> None:
        self.starts += 1
        self.iterations += res.nit
        self.evaluations += res.nfev


@dataclass
class IKBatchResult:
    """The outcome of :func:`solve_ik_batch`: one row per target.

    ``q (k, n)`` is each target's solution, or its closest pose found where ``success`` is
    False; ``position_error`` (m) and ``rotation_error`` (rad) are judged by the arm's numpy
    FK (:meth:`Arm.fk`, independent of the engine), ``inside_limits`` against the bounds of
    the solve, and ``success`` is both errors within tolerance and inside the limits.
    ``starts`` and ``iterations`` are per target; ``time`` is the wall time of the call (s).
    """

    q: np.ndarray
    success: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    inside_limits: np.ndarray
    starts: np.ndarray
    iterations: np.ndarray
    arm: str
    tol_pos: float
    tol_rot: float
    time: float

    def __len__(self) -> int:
        return self.q.shape[0]

    def __str__(self) -> str:
        k = len(self)
        return (f"{self.arm}: {int(self.success.sum())}/{k} targets solved in {self.time * 1e3:.3g} ms "
                f"(max errors {np.nanmax(self.position_error, initial=0):.2e} m, "
                f"{np.nanmax(self.rotation_error, initial=0):.2e} rad)")


def check_targets(T: Any) -> np.ndarray:
    """A ``(k, 4, 4)`` stack of rigid transforms, or a one-line error naming the first bad one."""
    T = np.asarray(T, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or T.shape[0] < 1:
        raise ValueError(f"many targets must be an array of shape (k, 4, 4) with k >= 1, got shape {T.shape}")
    finite = np.isfinite(T).all(axis=(1, 2))
    R = T[:, :3, :3]
    with np.errstate(invalid="ignore"):
        dev = np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max(axis=(1, 2))
    ok = finite & (dev <= 1e-9) & (np.linalg.det(np.where(finite[:, None, None], R, np.eye(3))) > 0) & \
        np.all(T[:, 3] == [0.0, 0.0, 0.0, 1.0], axis=1)
    if not ok.all():
        i = int(np.argmin(ok))
        why = "non-finite entries" if not finite[i] else "no rigid transform (rotation block orthonormal to 1e-9, " \
            "last row 0 0 0 1; project a rounded rotation with make_target)"
        raise ValueError(f"target {i} of {T.shape[0]}: {why}")
    return np.ascontiguousarray(T)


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
    solver = _solver(arm, release_limits=release_limits, tol_pos=tol_pos, tol_rot=tol_rot, restarts=restarts,
                     position_only=position_only)
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        seed = np.random.SeedSequence(int(seed))  # one word per target, not the single-solve shortcut
    Q, _, stats = solver.engine.solve_many(T, seed, tol_pos=solver.tol_pos, tol_rot=solver.tol_rot,
                                           max_starts=restarts)
    if solver._wide:
        Q = canonical(arm, Q, solver.lower, solver.upper)
    F = arm.fk(Q)
    pos = np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=1)
    rot = rotation_angle(T[:, :3, :3], F[:, :3, :3])
    inside = np.all((Q >= solver.lower) & (Q <= solver.upper), axis=1)
    success = (pos <= solver.tol_pos) & (rot <= solver.tol_rot) & inside
    return IKBatchResult(q=Q, success=success, position_error=pos, rotation_error=rot, inside_limits=inside,
                         starts=stats[:, 1].astype(np.int64), iterations=stats[:, 2].astype(np.int64),
                         arm=arm.name, tol_pos=solver.tol_pos, tol_rot=solver.tol_rot,
                         time=time.perf_counter() - t0)
