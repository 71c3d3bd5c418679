"""Serial arms: joints in standard or modified Denavit-Hartenberg form, forward kinematics and
the geometric Jacobian, vectorised over many configurations at once.

Conventions
-----------
Standard DH (the paper's, Sec. 3.2 and Tables 1 and 4; Paul 1981)::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

and joint ``i`` moves about (or along) the z axis of frame ``i - 1``.

Modified DH (Craig 1989; the row of joint ``i`` holds ``a_{i-1}, alpha_{i-1}``)::

    A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)

and joint ``i`` moves about (or along) the z axis of frame ``i``.

A revolute joint's variable is ``theta_i = q_i + theta_offset``; a prismatic joint's is
``d_i = q_i + d_offset``. The end-effector pose is ``base . A_1 ... A_n . tool``.

Both A matrices are linear in ``(cos theta, sin theta, d, 1)``, so one configuration batch is
built with a handful of array operations: ``A = c Mc + s Ms + d Md + M1`` with constant
``(n, 4, 4)`` basis matrices; only the chain product loops, over the joints (never over
configurations).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from optframe.errors import ShapeError

TWO_PI = 2.0 * math.pi

#: Sampling half-range (m) for a prismatic joint without limits.
PRISMATIC_SAMPLE_RANGE = 1.0


@dataclass(frozen=True)
class Joint:
    """One joint and the link after it (DH parameters in metres and radians).

    Parameters
    ----------
    a, alpha, d, theta : float
        DH link length, twist, offset and joint-angle offset. For a revolute joint ``theta``
        is added to the joint variable; for a prismatic joint ``d`` is.
    kind : {"revolute", "prismatic"}
    lower, upper : float
        Joint limits (rad or m); ``-inf``/``inf`` for none.
    name : str
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    kind: Literal["revolute", "prismatic"] = "revolute"
    lower: float = -math.inf
    upper: float = math.inf
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in ("revolute", "prismatic"):
            raise ValueError(f"joint {self.name!r}: kind must be 'revolute' or 'prismatic', got {self.kind!r}")
        for field in ("a", "alpha", "d", "theta"):
            if not math.isfinite(getattr(self, field)):
                raise ValueError(f"joint {self.name!r}: {field} must be finite, got {getattr(self, field)!r}")
        if math.isnan(self.lower) or math.isnan(self.upper) or self.lower > self.upper:
            raise ValueError(f"joint {self.name!r}: bad limits [{self.lower}, {self.upper}]")

    @property
    def revolute(self) -> bool:
        return self.kind == "revolute"


def _as_transform(T: Any, what: str) -> np.ndarray:
    T = np.eye(4) if T is None else np.array(T, dtype=float)
    if T.shape != (4, 4):
        raise ShapeError(f"{what} must be a 4x4 homogeneous transform, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError(f"{what} must be a rigid transform (rotation block orthonormal, last row 0 0 0 1)")
    return T


class Arm:
    """A serial chain of revolute and prismatic joints.

    Parameters
    ----------
    joints : sequence of Joint
    convention : {"standard", "modified"}
        Standard DH (Paul; the paper) or modified DH (Craig). See the module docstring.
    base, tool : (4, 4) array_like, optional
        Rigid transforms before the first and after the last joint.
    name : str
    source : str
        Where the parameters come from (shown by the catalog).
    max_solutions : int, optional
        Known maximum number of distinct IK solutions of a generic pose (PUMA 560: 8), used
        to stop an all-solutions search early. None when unknown or infinite (redundant arms).
    """

    def __init__(
        self,
        joints: Sequence[Joint],
        *,
        convention: Literal["standard", "modified"] = "standard",
        base: Any = None,
        tool: Any = None,
        name: str = "arm",
        source: str = "",
        max_solutions: int | None = None,
    ):
        joints = tuple(joints)
        if not joints:
            raise ValueError("an arm needs at least one joint")
        if not all(isinstance(j, Joint) for j in joints):
            raise TypeError("joints must be Joint instances")
        if convention not in ("standard", "modified"):
            raise ValueError(f"convention must be 'standard' or 'modified', got {convention!r}")
        self.joints = joints
        self.convention = convention
        self.name = name
        self.source = source
        self.max_solutions = max_solutions
        self.base = _as_transform(base, f"{name}: base")
        self.tool = _as_transform(tool, f"{name}: tool")
        self.n = len(joints)
        self.revolute = np.array([j.revolute for j in joints])
        self.prismatic = ~self.revolute
        self.lower = np.array([j.lower for j in joints], dtype=float)
        self.upper = np.array([j.upper for j in joints], dtype=float)
        self._has_base = not np.array_equal(self.base, np.eye(4))
        self._has_tool = not np.array_equal(self.tool, np.eye(4))
        self._build_basis()
        # Read-only, so one Arm can be shared (the catalog caches its arms).
        for a in (self.revolute, self.prismatic, self.lower, self.upper, self.base, self.tool):
            a.setflags(write=False)

    # ----------------------------------------------------------------- construction
    def _build_basis(self) -> None:
        """Constant matrices with A_i(q) = c_i Mc_i + s_i Ms_i + dist_i Md_i + M1_i."""
        n = self.n
        a = np.array([j.a for j in self.joints])
        ca = np.cos([j.alpha for j in self.joints])
        sa = np.sin([j.alpha for j in self.joints])
        # Exact zeros for the common +-90 degree twists keep FK free of 6e-17 noise.
        ca[np.abs(ca) < 1e-15] = 0.0
        sa[np.abs(sa) < 1e-15] = 0.0
        Mc, Ms, Md, M1 = (np.zeros((n, 4, 4)) for _ in range(4))
        if self.convention == "standard":
            Mc[:, 0, 0], Mc[:, 1, 1], Mc[:, 1, 2], Mc[:, 0, 3] = 1.0, ca, -sa, a
            Ms[:, 1, 0], Ms[:, 0, 1], Ms[:, 0, 2], Ms[:, 1, 3] = 1.0, -ca, sa, a
            Md[:, 2, 3] = 1.0
            M1[:, 2, 1], M1[:, 2, 2], M1[:, 3, 3] = sa, ca, 1.0
        else:
            Mc[:, 0, 0], Mc[:, 1, 1], Mc[:, 2, 1] = 1.0, ca, sa
            Ms[:, 0, 1], Ms[:, 1, 0], Ms[:, 2, 0] = -1.0, ca, sa
            Md[:, 1, 3], Md[:, 2, 3] = -sa, ca
            M1[:, 0, 3], M1[:, 1, 2], M1[:, 2, 2], M1[:, 3, 3] = a, -sa, ca, 1.0
        theta = np.array([j.theta for j in self.joints])
        dist = np.array([j.d for j in self.joints])
        # Fixed parts fold into M1: a prismatic joint's fixed angle, a revolute joint's offset d.
        rev = self.revolute[:, None, None]
        c0, s0 = np.cos(theta)[:, None, None], np.sin(theta)[:, None, None]
        self._M1 = M1 + np.where(rev, dist[:, None, None] * Md, c0 * Mc + s0 * Ms)
        self._Mc = np.where(rev, Mc, 0.0)[:, None]       # (n, 1, 4, 4), broadcast over k
        self._Ms = np.where(rev, Ms, 0.0)[:, None]
        self._Md = np.where(rev, 0.0, Md)[:, None]
        self._M1 = self._M1[:, None]
        self._theta0 = np.where(self.revolute, theta, 0.0)[:, None]  # (n, 1)
        self._d0 = np.where(self.revolute, 0.0, dist)[:, None]
        self._rev_idx = np.flatnonzero(self.revolute)
        self._pri_idx = np.flatnonzero(self.prismatic)
        # Frame whose z axis carries joint i: frame i-1 (standard) or frame i (modified).
        self._axis_frame = np.arange(self.n) + (0 if self.convention == "standard" else 1)

    def replace(self, **changes: Any) -> Arm:
        """A copy with some constructor arguments changed (joints, base, tool, name, ...)."""
        kw = dict(joints=self.joints, convention=self.convention, base=self.base, tool=self.tool,
                  name=self.name, source=self.source, max_solutions=self.max_solutions)
        kw.update(changes)
        return Arm(**kw)

    def released(self) -> Arm:
        """The same arm with every joint limit removed (``-inf, inf``)."""
        joints = [replace(j, lower=-math.inf, upper=math.inf) for j in self.joints]
        return self.replace(joints=joints, name=self.name)

    # ----------------------------------------------------------------- kinematics
    def _batch(self, Q: Any) -> tuple[np.ndarray, bool]:
        Q = np.asarray(Q, dtype=float)
        if Q.ndim == 1 and Q.shape[0] == self.n:
            return Q[None, :], True
        if Q.ndim == 2 and Q.shape[1] == self.n:
            return Q, False
        raise ShapeError(f"{self.name}: joint values have shape {Q.shape}, expected ({self.n},) or (k, {self.n})")

    def link_matrices(self, Q: np.ndarray) -> np.ndarray:
        """The DH matrices ``A_i`` of a batch ``Q (k, n)``, laid out ``(n, k, 4, 4)``."""
        QT = Q.T
        theta = QT * self.revolute[:, None] + self._theta0 if self._pri_idx.size else QT + self._theta0
        A = np.cos(theta)[..., None, None] * self._Mc + np.sin(theta)[..., None, None] * self._Ms + self._M1
        if self._pri_idx.size:
            A += (QT * self.prismatic[:, None] + self._d0)[..., None, None] * self._Md
        return A

    def _frames_nk(self, Q: np.ndarray) -> np.ndarray:
        """Frames ``base, base A_1, ..., base A_1...A_n`` laid out ``(n + 1, k, 4, 4)``."""
        A = self.link_matrices(Q)
        F = np.empty((self.n + 1, Q.shape[0], 4, 4))
        F[0] = self.base
        for i in range(self.n):  # the chain product: a loop over the few joints only
            np.matmul(F[i], A[i], out=F[i + 1])
        return F

    def _end(self, F: np.ndarray) -> np.ndarray:
        return F[-1] @ self.tool if self._has_tool else F[-1]

    def fk(self, Q: Any) -> np.ndarray:
        """End-effector pose: ``(n,) -> (4, 4)`` or ``(k, n) -> (k, 4, 4)``."""
        Q, single = self._batch(Q)
        T = self._end(self._frames_nk(Q))
        return T[0].copy() if single else T

    def frames(self, Q: Any) -> np.ndarray:
        """All frames ``0..n`` and the tool frame: ``(k, n + 2, 4, 4)`` (``(n + 2, 4, 4)`` for one)."""
        Q, single = self._batch(Q)
        F = self._frames_nk(Q)
        out = np.concatenate([F, self._end(F)[None]]).transpose(1, 0, 2, 3)
        return out[0] if single else out

    def axes(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(T, Z, P)`` for a batch: end poses ``(k, 4, 4)``, joint axes ``z_i`` and points
        ``p_i`` on them ``(k, n, 3)``, in the base (world) frame."""
        F = self._frames_nk(Q)
        T = self._end(F)
        Fa = F[self._axis_frame]  # (n, k, 4, 4)
        Z = Fa[:, :, :3, 2].transpose(1, 0, 2)
        P = Fa[:, :, :3, 3].transpose(1, 0, 2)
        return T, Z, P

    def fk_jacobian(self, Q: Any) -> tuple[np.ndarray, np.ndarray]:
        """End pose and geometric Jacobian ``(k, 6, n)`` (rows: linear velocity of the tool
        point, then angular velocity, both in the base frame)."""
        Qb, single = self._batch(Q)
        T, Z, P = self.axes(Qb)
        J = geometric_jacobian(T[:, :3, 3], Z, P, self.revolute)
        return (T[0], J[0]) if single else (T, J)

    def jacobian(self, Q: Any) -> np.ndarray:
        """Geometric Jacobian: ``(n,) -> (6, n)`` or ``(k, n) -> (k, 6, n)``."""
        return self.fk_jacobian(Q)[1]

    # ----------------------------------------------------------------- joint space
    def within_limits(self, Q: Any, tol: float = 0.0) -> np.ndarray | bool:
        """Whether each configuration is inside the joint limits (``tol`` of slack)."""
        Qb, single = self._batch(Q)
        inside = np.all((Qb >= self.lower - tol) & (Qb <= self.upper + tol), axis=1)
        return bool(inside[0]) if single else inside

    def wrap(self, Q: Any) -> np.ndarray:
        """Revolute joint values wrapped to ``[-pi, pi)``; prismatic values unchanged."""
        Q = np.array(Q, dtype=float)
        Q[..., self.revolute] = wrap_angle(Q[..., self.revolute])
        return Q

    def sample_box(self) -> tuple[np.ndarray, np.ndarray]:
        """A finite box holding every distinct configuration inside the limits.

        A revolute joint whose range is wider than a full turn (or unlimited) is sampled over
        one turn inside its range; an unlimited prismatic joint over +-PRISMATIC_SAMPLE_RANGE.
        """
        lo, hi = self.lower.copy(), self.upper.copy()
        wide = self.revolute & ~(hi - lo <= TWO_PI)
        centre = np.clip(0.0, lo + math.pi, hi - math.pi)
        lo[wide], hi[wide] = centre[wide] - math.pi, centre[wide] + math.pi
        free = self.prismatic & ~np.isfinite(lo)
        lo[free] = np.where(np.isfinite(hi[free]), hi[free] - 2 * PRISMATIC_SAMPLE_RANGE, -PRISMATIC_SAMPLE_RANGE)
        free = self.prismatic & ~np.isfinite(hi)
        hi[free] = lo[free] + 2 * PRISMATIC_SAMPLE_RANGE
        return lo, hi

    def random_configurations(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``k`` configurations uniform in :meth:`sample_box`."""
        lo, hi = self.sample_box()
        return lo + rng.random((k, self.n)) * (hi - lo)

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name, "dof": self.n, "convention": self.convention,
            "joints": "".join("R" if r else "P" for r in self.revolute),
            "limits": bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any()),
            "source": self.source,
        }

    def __repr__(self) -> str:
        kinds = "".join("R" if r else "P" for r in self.revolute)
        return f"<Arm {self.name!r} {kinds} {self.convention} DH>"


def wrap_angle(x: Any) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    return np.mod(np.asarray(x) + math.pi, TWO_PI) - math.pi


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (numpy's ``np.cross`` costs several times more for
    the small arrays of kinematics)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def geometric_jacobian(p: np.ndarray, Z: np.ndarray, P: np.ndarray, revolute: np.ndarray) -> np.ndarray:
    """Geometric Jacobian ``(k, 6, n)`` from the tool point ``p (k, 3)`` and the joint axes.

    Revolute column: ``[z_i x (p - p_i); z_i]``; prismatic column: ``[z_i; 0]``.
    """
    Jv = np.where(revolute[:, None], cross(Z, p[:, None, :] - P), Z)
    Jw = Z * revolute[:, None]
    return np.concatenate([Jv, Jw], axis=2).transpose(0, 2, 1)
