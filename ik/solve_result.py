"""The results of ``solve_ik`` and ``solve_ik_batch`` (one solution, one solve, one batch), the
default options and the checks of the options and targets (one-line errors naming the value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .arm import TWO_PI, Arm
from .targets import Target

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
        out: np.ndarray = np.degrees(self.q)
        return out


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
        head = (
            f"{self.arm}: {'success' if self.success else 'FAILURE'} ({self.method}, {self.starts} starts, "
            f"{self.time * 1e3:.3g} ms) - {self.message}"
        )
        rows = self.solutions or ([] if self.best is None else [self.best])
        return "\n".join([head] + [format_solution(i + 1, s) for i, s in enumerate(rows)])


def format_solution(number: int, s: IKSolution) -> str:
    angles = " ".join(f"{v:10.4f}" for v in s.q_deg)
    # With released limits the problem's bounds are wider than the arm's joint limits: say both.
    limits = "inside the bounds" if s.inside_limits else "OUTSIDE the bounds"
    arm_limits = (
        ""
        if s.within_arm_limits == s.inside_limits
        else (" and the arm's joint limits" if s.within_arm_limits else " but outside the arm's joint limits")
    )
    return (
        f"{number:3d}  [{angles}] deg  pos err {s.position_error:.2e} m  rot err {s.rotation_error:.2e} rad  "
        f"{limits}{arm_limits}"
    )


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
        hint = (
            " (every orientation is within pi rad: use position_only for any orientation)" if upper == math.pi else ""
        )
        raise ValueError(f"{name} must be at most {upper:g} {unit}, got {value!r}{hint}")
    return v


def check_count(name: str, value: Any, upper: int = MAX_RESTARTS) -> int:
    """An integer in ``[1, upper]``, or a one-line error naming the value."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, np.integer, float, np.floating))
        or not float(value).is_integer()
        or not 1 <= value <= upper
    ):
        raise ValueError(f"{name} must be a whole number from 1 to {upper:g}, got {value!r}")
    return int(value)


def check_objective(position: Any, orientation: Any, w_rot: Any, position_only: bool) -> float:
    """The weight of the orientation term (0 for position-only IK) after checking the terms of
    the objective (see :class:`~optframe.ik.objective.IKProblem`), or a one-line error naming the value.
    """
    if position_only:
        if w_rot not in (0.0, 1.0):
            raise ValueError(f"position_only=True has no orientation term: w_rot={w_rot!r} would be ignored")
        w_rot = 0.0
    if position not in ("squared", "norm"):
        raise ValueError(f"position must be 'squared' or 'norm', got {position!r}")
    if orientation not in ("paper", "frame"):
        raise ValueError(f"orientation must be 'paper' or 'frame', got {orientation!r}")
    if not (w_rot >= 0 and math.isfinite(w_rot)):
        raise ValueError(f"w_rot must be a finite non-negative weight, got {w_rot!r}")
    return float(w_rot)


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
            f"seeds to sample it)"
        )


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
    False; ``position_error`` (m) and ``rotation_error`` (rad) are those of that configuration
    (the engine's errors at a solution, as for a single solve, its FK tested against
    :meth:`Arm.fk`; the numpy FK's for a closest pose), ``inside_limits`` against the bounds
    of the solve, and ``success`` is both errors within tolerance and inside the limits.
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
        count: int = self.q.shape[0]
        return count

    def __str__(self) -> str:
        k = len(self)
        return (
            f"{self.arm}: {int(self.success.sum())}/{k} targets solved in {self.time * 1e3:.3g} ms "
            f"(max errors {np.nanmax(self.position_error, initial=0):.2e} m, "
            f"{np.nanmax(self.rotation_error, initial=0):.2e} rad)"
        )


def check_targets(T: Any) -> np.ndarray:
    """A ``(k, 4, 4)`` stack of rigid transforms, or a one-line error naming the first bad one."""
    T = np.asarray(T, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or T.shape[0] < 1:
        raise ValueError(f"many targets must be an array of shape (k, 4, 4) with k >= 1, got shape {T.shape}")
    finite = np.isfinite(T).all(axis=(1, 2))
    R = T[:, :3, :3]
    with np.errstate(invalid="ignore"):
        dev = np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max(axis=(1, 2))
    ok = (
        finite
        & (dev <= 1e-9)
        & (np.linalg.det(np.where(finite[:, None, None], R, np.eye(3))) > 0)
        & np.all(T[:, 3] == [0.0, 0.0, 0.0, 1.0], axis=1)
    )
    if not ok.all():
        i = int(np.argmin(ok))
        why = (
            "non-finite entries"
            if not finite[i]
            else "no rigid transform (rotation block orthonormal to 1e-9, "
            "last row 0 0 0 1; project a rounded rotation with make_target)"
        )
        raise ValueError(f"target {i} of {T.shape[0]}: {why}")
    return np.ascontiguousarray(T)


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
    out: np.ndarray = np.all(direct | (arm.revolute & modular), axis=1)
    return out
