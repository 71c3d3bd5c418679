"""The inverse kinematics problem: the paper's error e(theta) (Eqs. 1-4) with joint limits as
bounds, its analytic gradient (Eqs. 16-17), residuals for least-squares stages, a
well-conditioned orientation term, the CCD hook of Wang and Chen (1991), and a judge on the
true errors.

Objective (``position``, ``orientation``, weight ``w = w_rot``)::

    e(theta) = dp(theta) + w do(theta)                                    (Eq. 3)
    dp = ||P_d - P_h||           position="norm"    (Eq. 1 as printed)
    dp = ||P_d - P_h||^2         position="squared" (default; Eqs. 16-17 differentiate this)
    do = sum_j (d_j . h_j - 1)^2        orientation="paper" (Eq. 2; quartic in the angle)
    do = sum_j ||d_j - h_j||^2          orientation="frame" (= 4 (1 - cos phi), quadratic)

where ``R_d = [d_1, d_2, d_3]``, ``R_h = [h_1, h_2, h_3]`` and ``phi`` is the angle of
``R_d^T R_h``. Near a solution the paper's term is about ``phi^4 / 2``, so a small e can hide
a visible orientation error; success is therefore judged on the position error (m) and the
angle (rad) separately, never on e. ``position_only=True`` keeps ``dp`` alone (``w = 0``,
residuals ``P_h - P_d``) and judges the position only: reaching a point with any orientation.

Joint limits
    The arm's limits are the bounds (Eq. 4). With ``release_limits=True`` revolute joints get
    the bounds ``[-pi, pi]`` and are marked :attr:`IKProblem.periodic` (every configuration
    has one representative there, the box stays finite for global stages such as EM, and a
    local stage may wrap those variables instead of clipping them); prismatic joints keep
    their limits. Revolute joints without limits (URDF ``continuous`` joints) are periodic the
    same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from optframe.problem import Problem

from .arm import Arm, cross, geometric_jacobian, wrap_angle
from .catalog import get_robot
from .solve_result import check_objective, check_tolerance, within_arm_limits
from .targets import Target, as_target, rotation_angle

#: Default tolerances of the judge: position error (m) and orientation angle (rad).
#: The objective's position and orientation terms (see the module docstring).
PositionMode = Literal["squared", "norm"]
OrientationMode = Literal["paper", "frame"]

TOL_POS = 1e-6
TOL_ROT = 1e-6


@dataclass(frozen=True)
class PoseError:
    """True errors of a configuration: position (m), orientation angle of ``R_d^T R`` (rad),
    and whether the joints are inside the limits.
    """

    position: float
    rotation: float
    inside_limits: bool

    def ok(self, tol_pos: float = TOL_POS, tol_rot: float = TOL_ROT) -> bool:
        return self.position <= tol_pos and self.rotation <= tol_rot and self.inside_limits


class IKProblem(Problem):
    """Minimise the pose error of ``arm`` with respect to ``target`` (paper Eq. 4).

    Parameters
    ----------
    arm : Arm or str
        An arm or a catalog name.
    target : Target, (4, 4) array_like, or (position, rotation)
    position : {"squared", "norm"}
        Position term: ``||P_d - P_h||^2`` (default) or the norm, as Eq. 1 prints it.
    orientation : {"paper", "frame"}
        Orientation term: the paper's Eq. 2 or the well-conditioned ``sum ||d_j - h_j||^2``.
    w_rot : float
        Weight of the orientation term (1 in the paper).
    release_limits : bool
        Replace revolute limits by the periodic box ``[-pi, pi]`` (see the module docstring).
    tol_pos, tol_rot : float
        Tolerances of :meth:`judge` (m and rad).
    position_only : bool
        Reach the target's position with any orientation: no orientation term (``w = 0``; a
        ``w_rot`` other than its default is an error) and no angle tolerance (``tol_rot`` is
        ignored). The angle is still reported.
    """

    def __init__(
        self,
        arm: Arm | str,
        target: Target | Any,
        *,
        position: PositionMode = "squared",
        orientation: OrientationMode = "paper",
        w_rot: float = 1.0,
        release_limits: bool = False,
        tol_pos: float = TOL_POS,
        tol_rot: float = TOL_ROT,
        position_only: bool = False,
        name: str | None = None,
    ):
        arm = get_robot(arm)
        w_rot = check_objective(position, orientation, w_rot, position_only)
        self.arm = arm
        self.target = as_target(target, arm)
        self.position_mode = position
        self.orientation_mode = orientation
        self.w_rot = float(w_rot)
        self.release_limits = bool(release_limits)
        self.position_only = bool(position_only)
        self.tol_pos = check_tolerance("tol_pos", tol_pos, "m")
        self.tol_rot = math.inf if position_only else check_tolerance("tol_rot", tol_rot, "rad", upper=math.pi)
        lower, upper = arm.lower.copy(), arm.upper.copy()
        #: Variables with period 2 pi over their bounds (revolute joints with released limits).
        # (and unlimited revolute joints, e.g. URDF continuous joints: one turn holds them all).
        self.periodic = arm.revolute & (self.release_limits | (np.isneginf(arm.lower) & np.isposinf(arm.upper)))
        lower[self.periodic], upper[self.periodic] = -math.pi, math.pi
        super().__init__(lower, upper, name=name or f"ik:{arm.name}", f_star=0.0)
        self._Pd = self.target.T[:3, 3].copy()
        self._Rd = self.target.T[:3, :3].copy()

    # ----------------------------------------------------------------- capabilities
    @property
    def has_residuals(self) -> bool:
        """Residuals exist for the squared position term (e is then their sum of squares)."""
        return self.position_mode == "squared"

    # ----------------------------------------------------------------- objective
    def _terms(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        T, Z, P = self.arm.axes(X)
        return T, Z, P, T[:, :3, 3] - self._Pd

    def _orientation(self, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``do`` (k,) and the dot products ``d_j . h_j`` (k, 3)."""
        dots = np.einsum("ij,kij->kj", self._Rd, R)
        if self.orientation_mode == "paper":
            return np.sum((dots - 1.0) ** 2, axis=1), dots
        return 2.0 * (3.0 - dots.sum(axis=1)), dots  # sum_j ||d_j - h_j||^2 for unit vectors

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        T = self.arm.fk(X)
        diff = T[:, :3, 3] - self._Pd
        dp = np.einsum("ki,ki->k", diff, diff)
        if self.position_mode == "norm":
            dp = np.sqrt(dp)
        out: np.ndarray = dp + self.w_rot * self._orientation(T[:, :3, :3])[0]
        return out

    def _value_and_gradient(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """e and its gradient, sharing one forward-kinematics pass (Eqs. 16-17).

        Revolute joint i (Eq. 17)::

            de/dtheta_i = 2 z_i . { (P_d - P_h) x P_ih + w sum_j (d_j . h_j - 1)(h_j x d_j) }

        with ``P_ih = P_h - p_i`` the vector from a point of axis i to the end effector;
        prismatic joint i (Eq. 16): ``2 z_i . (P_h - P_d)``. For the "frame" orientation the
        sum becomes ``-w sum_j (h_j x d_j)`` (the derivative of ``-2 w sum_j d_j . h_j``); for
        the "norm" position term the position part is divided by ``2 ||P_d - P_h||``.
        """
        T, Z, P, diff = self._terms(X)
        R = T[:, :3, :3]
        do, dots = self._orientation(R)
        dist2 = np.einsum("ki,ki->k", diff, diff)
        hxd = cross(np.swapaxes(R, 1, 2), self._Rd.T[None])  # rows h_j x d_j, (k, 3, 3)
        if self.orientation_mode == "paper":
            w_vec = np.einsum("kj,kji->ki", dots - 1.0, hxd)
        else:
            w_vec = -hxd.sum(axis=1)
        pos_scale = np.ones_like(dist2)
        if self.position_mode == "norm":
            dist = np.sqrt(dist2)
            pos_scale = np.divide(0.5, dist, out=np.zeros_like(dist), where=dist > 0)
        # Eq. 17: (P_d - P_h) x P_ih, scaled for the norm form, plus the orientation vector.
        pos_part = cross(-diff[:, None, :], T[:, None, :3, 3] - P) * pos_scale[:, None, None]
        V = pos_part + self.w_rot * w_vec[:, None, :]
        G = 2.0 * np.einsum("kni,kni->kn", Z, V)
        if self.arm.prismatic.any():  # Eq. 16
            Gp = 2.0 * np.einsum("kni,ki->kn", Z, diff) * pos_scale[:, None]
            G = np.where(self.arm.prismatic, Gp, G)
        f = (np.sqrt(dist2) if self.position_mode == "norm" else dist2) + self.w_rot * do
        return f, G

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        return self._value_and_gradient(X)[1]

    # ----------------------------------------------------------------- least squares
    def _residuals(self, X: np.ndarray) -> np.ndarray:
        """Residuals r with e = sum(r**2) (squared position only).

        ``position_only``: ``P_h - P_d`` (3);
        "paper": ``[P_h - P_d, sqrt(w) (d_j . h_j - 1)]`` (6);
        "frame": ``[P_h - P_d, sqrt(w) (h_j - d_j)]`` (12).
        """
        self._need_squared()
        T = self.arm.fk(X)
        return self._residuals_from(T)

    def _residuals_from(self, T: np.ndarray) -> np.ndarray:
        diff: np.ndarray = T[:, :3, 3] - self._Pd
        if self.position_only:
            return diff
        R = T[:, :3, :3]
        sw = math.sqrt(self.w_rot)
        if self.orientation_mode == "paper":
            return np.concatenate([diff, sw * (np.einsum("ij,kij->kj", self._Rd, R) - 1.0)], axis=1)
        return np.concatenate([diff, sw * (np.swapaxes(R, 1, 2) - self._Rd.T).reshape(-1, 9)], axis=1)

    def _residual_jacobian(self, X: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`_residuals`, ``(k, m, n)``.

        Position rows: the linear rows of the geometric Jacobian. Orientation rows for a
        revolute joint: ``d(d_j . h_j)/dtheta_i = z_i . (h_j x d_j)`` ("paper") or
        ``dh_j/dtheta_i = z_i x h_j`` ("frame"); zero for a prismatic joint.
        """
        self._need_squared()
        T, Z, P = self.arm.axes(X)
        Jg = geometric_jacobian(T[:, :3, 3], Z, P, self.arm.revolute)
        if self.position_only:
            return Jg[:, :3, :]
        R = T[:, :3, :3]
        Zr = Z * self.arm.revolute[:, None]  # (k, n, 3); prismatic joints do not turn h_j
        sw = math.sqrt(self.w_rot)
        if self.orientation_mode == "paper":
            hxd = cross(np.swapaxes(R, 1, 2), self._Rd.T[None])  # (k, 3 j, 3)
            Jo = np.einsum("kji,kni->kjn", hxd, Zr)
        else:
            H = np.swapaxes(R, 1, 2)  # (k, 3 j, 3): h_j as rows
            Jo = cross(Zr[:, None, :, :], H[:, :, None, :])  # (k, j, n, 3)
            Jo = Jo.transpose(0, 1, 3, 2).reshape(-1, 9, self.n)
        return np.concatenate([Jg[:, :3, :], sw * Jo], axis=1)

    def _need_squared(self) -> None:
        if self.position_mode != "squared":
            raise NotImplementedError(
                f"{self.name}: residuals need position='squared' (Eq. 1's norm is not a sum of squares)"
            )

    # ----------------------------------------------------------------- CCD hook
    def ccd_update(self, x: np.ndarray, i: int) -> float:
        """The closed-form best value of joint ``i`` with the others fixed (Wang and Chen 1991);
        the hook the ``ccd`` algorithm calls.

        Revolute joint: rotating by ``phi`` about axis ``z`` through ``p`` turns ``P_h - p`` and
        every ``h_j``; ``||P_d - P_h||^2 + w sum ||d_j - h_j||^2`` is then
        ``const - 2 g(phi)`` with ``g = sum_k w_k u_k . Rot(phi) v_k`` over the pairs
        ``(P_d - p, P_h - p)`` (weight 1) and ``(d_j, h_j)`` (weight w), i.e.
        ``g = A cos(phi) + B sin(phi) + C`` with ``A = sum w (u.v - (u.z)(v.z))`` and
        ``B = sum w z.(v x u)``; its maximum is at ``phi = atan2(B, A)``. This is the exact
        minimiser for orientation="frame" and Wang and Chen's alignment rule otherwise. With
        limits, ``g`` falls with the angular distance from that maximum, so the best feasible
        angle is the maximum itself (shifted by 2 pi if that fits) or the nearer limit.
        Prismatic joint: the exact minimiser ``t = z . (P_d - P_h)``, clipped to the limits.
        """
        x = np.array(x, dtype=float)
        T, Z, P = self.arm.axes(x[None, :])
        z, p, Ph = Z[0, i], P[0, i], T[0, :3, 3]
        if not self.arm.revolute[i]:
            return float(np.clip(x[i] + z @ (self._Pd - Ph), self.lower[i], self.upper[i]))
        U = np.vstack([self._Pd - p, self._Rd.T])  # u_k rows
        V = np.vstack([Ph - p, T[0, :3, :3].T])  # v_k rows
        w = np.array([1.0, self.w_rot, self.w_rot, self.w_rot])
        uz, vz = U @ z, V @ z
        A = np.sum(w * (np.einsum("ij,ij->i", U, V) - uz * vz))
        B = np.sum(w * (cross(V, U) @ z))
        return self._best_angle(x[i] + math.atan2(B, A), i)

    def _best_angle(self, theta: float, i: int) -> float:
        lo, hi = self.lower[i], self.upper[i]
        if self.periodic[i]:
            return float(wrap_angle(theta))
        for shift in (0.0, -2 * math.pi, 2 * math.pi):
            if lo <= theta + shift <= hi:
                return float(theta + shift)
        dist_lo, dist_hi = abs(wrap_angle(lo - theta)), abs(wrap_angle(hi - theta))
        return float(lo if dist_lo <= dist_hi else hi)

    # ----------------------------------------------------------------- judging
    def errors(self, X: Any) -> PoseError | list[PoseError]:
        """True errors at a point ``(n,)`` (one :class:`PoseError`) or a batch (a list)."""
        Xb, single = self._checked(X)
        pos, rot, inside = self.error_arrays(Xb)
        out = [PoseError(float(a), float(b), bool(c)) for a, b, c in zip(pos, rot, inside, strict=True)]
        return out[0] if single else out

    def error_arrays(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position errors (m), angles (rad) and inside-limits flags for a batch ``(k, n)``."""
        T = self.arm.fk(X)
        pos = np.linalg.norm(T[:, :3, 3] - self._Pd, axis=1)
        rot = rotation_angle(self._Rd, T[:, :3, :3])
        inside = np.all((X >= self.lower) & (X <= self.upper), axis=1)
        return pos, rot, inside

    def run_metrics(self, x: Any) -> dict[str, Any]:
        """What a study stores with a run that ended at ``x`` (its ``extra``): the true errors,
        the limits, and the paper's own error.

        ``position_error`` (m) and ``angle_error`` (rad, also ``angle_error_deg``) are the
        judge's quantities; ``inside_limits`` refers to this problem's bounds and
        ``within_arm_limits`` to the arm's physical limits (revolute joints modulo 2 pi; they
        differ only with released limits); ``paper_e`` is Eqs. 1-3 as printed,
        ``||P_d - P_h|| + sum_j (d_j . h_j - 1)^2`` (the run's ``fun`` is this problem's
        objective, by default with the squared position term).
        """
        x = np.asarray(x, dtype=float).reshape(1, -1)
        pos, rot, inside = self.error_arrays(x)
        T = self.arm.fk(x)
        dots = np.einsum("ij,kij->kj", self._Rd, T[:, :3, :3])
        paper_e = pos + np.sum((dots - 1.0) ** 2, axis=1)
        return {
            "position_error": float(pos[0]),
            "angle_error": float(rot[0]),
            "angle_error_deg": float(np.degrees(rot[0])),
            "inside_limits": bool(inside[0]),
            "within_arm_limits": bool(within_arm_limits(self.arm, x)[0]),
            "paper_e": float(paper_e[0]),
        }

    def judge(self, x: np.ndarray, fun: float, atol: float | None = None) -> bool:
        """Success: position error <= tol_pos, angle <= tol_rot, inside the limits (``fun`` and
        ``atol`` are ignored: a small e is not a solution).
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,) or not np.isfinite(x).all():
            return False
        err = self.errors(x)
        assert isinstance(err, PoseError)  # x is one point (checked above)
        return err.ok(self.tol_pos, self.tol_rot)

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d.update(
            arm=self.arm.name,
            position=self.position_mode,
            orientation=self.orientation_mode,
            w_rot=self.w_rot,
            release_limits=self.release_limits,
            tol_pos=self.tol_pos,
            tol_rot=self.tol_rot,
            position_only=self.position_only,
        )
        return d
