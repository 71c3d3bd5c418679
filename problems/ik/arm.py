"""Serial arms on one general kinematic form, of which standard and modified
Denavit-Hartenberg (and URDF, :mod:`.urdf`) are constructors; forward kinematics and the
geometric Jacobian, vectorised over many configurations at once.

The general form (:class:`SerialChain`)
---------------------------------------
Joint ``i`` is a fixed rigid transform ``F_i`` followed by a motion ``M_i`` about (revolute)
or along (prismatic) a unit axis ``u_i`` of the frame ``F_i`` ends in, by the joint variable
``q_i + offset_i``; a fixed transform ``F_{n+1}`` (the tip) follows the last joint, and the
arm adds a base and a tool transform::

    T(q) = base . F_1 M_1 F_2 M_2 ... F_n M_n F_{n+1} . tool
    revolute:  M_i = [R(u_i, theta) 0; 0 1],  R = cos I + sin [u]x + (1 - cos) u u^T  (Rodrigues)
    prismatic: M_i = [I  dist u_i; 0 1]

Fixed joints (URDF) are folded into the neighbouring ``F``. The form is plain arrays (fixed
transforms ``(n + 1, 4, 4)``, axes ``(n, 3)``, joint kinds, offsets, limits), which a compiled
kernel can consume as they are.

The DH constructors
-------------------
Standard DH (the paper's, Sec. 3.2 and Tables 1 and 4; Paul 1981)::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

with joint ``i`` moving about the z axis of frame ``i - 1``: ``u_i = z``, ``F_1 = I`` and
``F_{i+1} = Tz(d_i) Tx(a_i) Rx(alpha_i)`` for a revolute joint (``Tz`` commutes with ``Rz``),
``Rz(theta_i) Tx(a_i) Rx(alpha_i)`` for a prismatic one.

Modified DH (Craig 1989; the row of joint ``i`` holds ``a_{i-1}, alpha_{i-1}``)::

    A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)

with joint ``i`` moving about the z axis of frame ``i``: ``F_i = Rx(alpha_{i-1}) Tx(a_{i-1})
Tz(d_i)`` (revolute) or ``Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i)`` (prismatic), ``F_{n+1} = I``.

A revolute joint's variable is ``theta_i = q_i + theta_offset``; a prismatic joint's is
``d_i = q_i + d_offset`` (the form's ``offset``).

Evaluation
----------
The chain product is evaluated as link matrices associated one of two ways, which give the
same product: ``L_i = M_i F_{i+1}`` after ``W_0 = base F_1`` ("motion first", the standard DH
grouping, where ``L_i`` is the DH matrix ``A_i``), or ``L_i = F_i M_i`` before ``F_{n+1} tool``
("fixed first": modified DH, where again ``L_i = A_i``, and URDF). So the catalog's DH arms
compute exactly the products they computed as DH rows (bit for bit). Each ``L_i`` is linear
in ``(cos theta, sin theta, dist, 1)``: ``L = c Mc + s Ms + dist Md + M1`` with constant
``(n, 4, 4)`` basis matrices, so one configuration batch is built with a handful of array
operations and only the chain product loops, over the joints (never over configurations).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np

from optframe.errors import ShapeError

if TYPE_CHECKING:
    from os import PathLike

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
    if not np.isfinite(T).all():
        raise ValueError(f"{what} has non-finite entries")
    if not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError(f"{what} must be a rigid transform (rotation block orthonormal, last row 0 0 0 1)")
    return T


# Elementary transforms of the DH constructors (cos and sin passed in, so the constructors
# decide where a +-90 degree twist is an exact zero).
def _rot_x(c: float, s: float) -> np.ndarray:
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _rot_z(c: float, s: float) -> np.ndarray:
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1]])


def _trans(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def _twist(alpha: float) -> tuple[float, float]:
    """cos and sin of a DH twist, exact zeros for the common +-90 degree twists (FK free of
    6e-17 noise).
    """
    c, s = math.cos(alpha), math.sin(alpha)
    return (0.0 if abs(c) < 1e-15 else c), (0.0 if abs(s) < 1e-15 else s)


def _readonly(a: Any, dtype: Any = float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class SerialChain:
    """The general serial-chain form (see the module docstring).

    Parameters
    ----------
    fixed : (n + 1, 4, 4) array_like
        ``F_1 .. F_n``, the rigid transform before each joint's motion, and ``F_{n+1}``, the
        tip transform after the last joint.
    axis : (n, 3) array_like
        Unit joint axes, each in the frame its ``F_i`` ends in.
    revolute : (n,) array_like of bool
        True: rotation about the axis; False: translation along it.
    offset : (n,) array_like, optional
        Added to the joint values (rad or m) before the motion (DH ``theta``/``d`` offsets).
    lower, upper : (n,) array_like, optional
        Joint limits (rad or m); ``-inf``/``inf`` for none.
    names : sequence of str, optional
    """

    fixed: np.ndarray
    axis: np.ndarray
    revolute: np.ndarray
    offset: np.ndarray | None = None
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        fixed = np.array(self.fixed, dtype=float)
        axis = np.array(self.axis, dtype=float)
        n = axis.shape[0] if axis.ndim == 2 else -1
        if n < 1 or axis.shape != (n, 3):
            raise ShapeError(f"chain axes must have shape (n, 3) with n >= 1, got {axis.shape}")
        if fixed.shape != (n + 1, 4, 4):
            raise ShapeError(f"a chain of {n} joints needs {n + 1} fixed transforms (n + 1, 4, 4), got {fixed.shape}")
        names = tuple(self.names) or tuple(f"q{i + 1}" for i in range(n))
        if len(names) != n:
            raise ValueError(f"a chain of {n} joints needs {n} names, got {len(names)}")
        for i, T in enumerate(fixed):
            _as_transform(T, f"fixed transform {i + 1}" + (f" (before joint {names[i]!r})" if i < n else " (tip)"))
        norms = np.linalg.norm(axis, axis=1)
        if not np.all(np.abs(norms - 1.0) <= 1e-9):
            bad = int(np.argmax(np.abs(norms - 1.0)))
            raise ValueError(f"joint {names[bad]!r}: axis {axis[bad].tolist()} is not a unit vector")
        rev = np.array(self.revolute, dtype=bool).reshape(-1)
        offset = np.zeros(n) if self.offset is None else np.array(self.offset, dtype=float).reshape(-1)
        lower = np.full(n, -math.inf) if self.lower is None else np.array(self.lower, dtype=float).reshape(-1)
        upper = np.full(n, math.inf) if self.upper is None else np.array(self.upper, dtype=float).reshape(-1)
        for what, a in (("joint kinds", rev), ("offsets", offset), ("lower limits", lower), ("upper limits", upper)):
            if a.shape != (n,):
                raise ShapeError(f"a chain of {n} joints needs {n} {what}, got {a.shape[0]}")
        if not np.isfinite(offset).all():
            raise ValueError(f"joint offsets must be finite, got {offset.tolist()}")
        for i in range(n):
            if math.isnan(lower[i]) or math.isnan(upper[i]) or lower[i] > upper[i]:
                raise ValueError(f"joint {names[i]!r}: bad limits [{lower[i]}, {upper[i]}]")
        for field_name, value in (("fixed", fixed), ("axis", axis), ("revolute", rev), ("offset", offset),
                                  ("lower", lower), ("upper", upper)):
            object.__setattr__(self, field_name, _readonly(value, value.dtype))
        object.__setattr__(self, "names", names)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.axis.shape[0]

    def with_limits(self, lower: Any, upper: Any) -> SerialChain:
        """The same chain with other joint limits."""
        return replace(self, lower=lower, upper=upper)


def dh_chain(joints: Sequence[Joint], convention: Literal["standard", "modified"]) -> SerialChain:
    """The general form of DH rows (see the module docstring for the two conventions)."""
    n = len(joints)
    fixed = np.empty((n + 1, 4, 4))
    fixed[0 if convention == "standard" else n] = np.eye(4)
    for i, j in enumerate(joints):
        ca, sa = _twist(j.alpha)
        # The fixed angle of a prismatic joint (the revolute one is the variable's offset).
        rz = np.eye(4) if j.revolute else _rot_z(math.cos(j.theta), math.sin(j.theta))
        dz = j.d if j.revolute else 0.0
        if convention == "standard":     # A_i = Rz(theta) Tz(d) . Tx(a) Rx(alpha): motion, then F_{i+1}
            fixed[i + 1] = (_trans(z=dz) if j.revolute else rz) @ _trans(x=j.a) @ _rot_x(ca, sa)
        else:                            # A_i = Rx(alpha) Tx(a) . Rz(theta) Tz(d): F_i, then motion
            fixed[i] = _rot_x(ca, sa) @ _trans(x=j.a) @ (_trans(z=dz) if j.revolute else rz)
    return SerialChain(
        fixed=fixed, axis=np.tile([0.0, 0.0, 1.0], (n, 1)), revolute=np.array([j.revolute for j in joints]),
        offset=np.array([j.theta if j.revolute else j.d for j in joints]),
        lower=np.array([j.lower for j in joints]), upper=np.array([j.upper for j in joints]),
        names=tuple(j.name or f"q{i + 1}" for i, j in enumerate(joints)),
    )


class Arm:
    """A serial chain of revolute and prismatic joints on the general form, with base and tool.

    ``Arm(joints, convention=...)`` builds it from DH rows (also :meth:`standard_dh` and
    :meth:`modified_dh`); :meth:`from_chain` from the general form; :meth:`from_urdf` from a
    URDF description.

    Parameters
    ----------
    joints : sequence of Joint
        DH rows (omit with ``chain``).
    convention : {"standard", "modified"}
        Standard DH (Paul; the paper) or modified DH (Craig). See the module docstring.
    base, tool : (4, 4) array_like, optional
        Rigid transforms before the first and after the last joint (after the tip).
    name : str
    source : str
        Where the parameters come from (shown by the catalog).
    max_solutions : int, optional
        Known maximum number of distinct IK solutions of a generic pose (PUMA 560: 8), used
        to stop an all-solutions search early. None when unknown or infinite (redundant arms).
    chain : SerialChain, optional
        The general form itself (instead of ``joints``); ``convention`` is then a label
        (default "general").
    """

    def __init__(
        self,
        joints: Sequence[Joint] = (),
        *,
        convention: str | None = None,
        base: Any = None,
        tool: Any = None,
        name: str = "arm",
        source: str = "",
        max_solutions: int | None = None,
        chain: SerialChain | None = None,
    ):
        if chain is None:
            joints = tuple(joints)
            if not joints:
                raise ValueError("an arm needs at least one joint")
            if not all(isinstance(j, Joint) for j in joints):
                raise TypeError("joints must be Joint instances")
            convention = "standard" if convention is None else convention
            if convention not in ("standard", "modified"):
                raise ValueError(f"convention must be 'standard' or 'modified', got {convention!r}")
            # The check above is what narrows the str to the Literal (mypy cannot see it).
            chain = dh_chain(joints, cast(Literal["standard", "modified"], convention))
            self.joints: tuple[Joint, ...] | None = joints
            # The association of the DH convention itself (see "Evaluation"): L_i = A_i.
            self.motion_first = convention == "standard"
        else:
            if not isinstance(chain, SerialChain):
                raise TypeError(f"chain must be a SerialChain, got {type(chain).__name__}")
            if tuple(joints):
                raise ValueError("give DH joints or a chain, not both")
            self.joints = None
            self.motion_first = False
            convention = "general" if convention is None else str(convention)
        self.chain = chain
        self.convention = convention
        self.name = name
        self.source = source
        self.max_solutions = max_solutions
        self.base = _as_transform(base, f"{name}: base")
        self.tool = _as_transform(tool, f"{name}: tool")
        self.n = chain.n
        # SerialChain.__post_init__ replaces None limits by arrays.
        assert chain.lower is not None and chain.upper is not None
        self.revolute = chain.revolute.copy()
        self.prismatic = ~self.revolute
        self.lower = chain.lower.copy()
        self.upper = chain.upper.copy()
        self.joint_names = chain.names
        self._has_base = not np.array_equal(self.base, np.eye(4))
        self._has_tool = not np.array_equal(self.tool, np.eye(4))
        self._build_basis()
        # Read-only, so one Arm can be shared (the catalog caches its arms).
        for a in (self.revolute, self.prismatic, self.lower, self.upper, self.base, self.tool):
            a.setflags(write=False)

    # ----------------------------------------------------------------- constructors
    @classmethod
    def standard_dh(cls, joints: Sequence[Joint], **kw: Any) -> Arm:
        """An arm from standard DH rows (Paul; the paper's convention)."""
        return cls(joints, convention="standard", **kw)

    @classmethod
    def modified_dh(cls, joints: Sequence[Joint], **kw: Any) -> Arm:
        """An arm from modified DH rows (Craig)."""
        return cls(joints, convention="modified", **kw)

    @classmethod
    def from_chain(cls, chain: SerialChain, **kw: Any) -> Arm:
        """An arm on a given general form (``base``, ``tool``, ``name``, ... as for Arm)."""
        return cls(chain=chain, **kw)

    @classmethod
    def from_urdf(cls, urdf: str | PathLike[str], base_link: str | None = None, tip_link: str | None = None,
                  **kw: Any) -> Arm:
        """An arm from a URDF file or string: the chain from ``base_link`` (default: the
        root) to ``tip_link`` (default: the only leaf). See :func:`.urdf.arm_from_urdf`.
        """
        from .urdf import arm_from_urdf  # yourdfpy is optional: imported on use

        return arm_from_urdf(urdf, base_link=base_link, tip_link=tip_link, **kw)

    def to_urdf(self, name: str | None = None) -> str:
        """The arm as a URDF description (see :func:`.urdf.arm_to_urdf`)."""
        from .urdf import arm_to_urdf

        return arm_to_urdf(self, name=name)

    # ----------------------------------------------------------------- construction
    def _build_basis(self) -> None:
        """Constant matrices with L_i(q) = c_i Mc_i + s_i Ms_i + dist_i Md_i + M1_i."""
        ch, n = self.chain, self.n
        u = ch.axis
        rev = self.revolute[:, None, None]
        # The motion about u: M = c Pc + s Ps + P1 (Rodrigues), or I + dist U along u.
        uu = u[:, :, None] * u[:, None, :]
        Pc, Ps, P1, U = (np.zeros((n, 4, 4)) for _ in range(4))
        Pc[:, :3, :3] = np.eye(3) - uu
        Ps[:, 0, 1], Ps[:, 0, 2], Ps[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
        Ps[:, 1, 0], Ps[:, 2, 0], Ps[:, 2, 1] = u[:, 2], -u[:, 1], u[:, 0]
        P1[:, :3, :3] = uu
        P1[:, 3, 3] = 1.0
        P1 = np.where(rev, P1, np.eye(4))
        U[:, :3, 3] = u
        if self.motion_first:
            F = ch.fixed[1:]
            Mc, Ms, M1, Md = Pc @ F, Ps @ F, P1 @ F, U @ F
            self._W0 = self.base @ ch.fixed[0]
            self._end_T = self.tool
        else:
            F = ch.fixed[:-1]
            Mc, Ms, M1, Md = F @ Pc, F @ Ps, F @ P1, F @ U
            self._W0 = self.base
            self._end_T = ch.fixed[-1] @ self.tool
        self._has_end = not np.array_equal(self._end_T, np.eye(4))
        self._Mc = np.where(rev, Mc, 0.0)[:, None]       # (n, 1, 4, 4), broadcast over k
        self._Ms = np.where(rev, Ms, 0.0)[:, None]
        self._Md = np.where(rev, 0.0, Md)[:, None]
        self._M1 = M1[:, None]
        offset = ch.offset
        assert offset is not None  # (filled in by SerialChain.__post_init__)
        self._theta0 = np.where(self.revolute, offset, 0.0)[:, None]  # (n, 1)
        self._d0 = np.where(self.revolute, 0.0, offset)[:, None]
        self._rev_idx = np.flatnonzero(self.revolute)
        self._pri_idx = np.flatnonzero(self.prismatic)
        # Frame in which joint i's axis is u_i: W_{i-1} (motion first) or W_i (fixed first).
        self._axis_frame = np.arange(self.n) + (0 if self.motion_first else 1)
        self._axes = u
        self._z_axes = bool(np.array_equal(u, np.tile([0.0, 0.0, 1.0], (n, 1))))

    def replace(self, **changes: Any) -> Arm:
        """A copy with some constructor arguments changed (joints or chain, base, tool, name, ...)."""
        kw: dict[str, Any] = dict(convention=self.convention, base=self.base, tool=self.tool, name=self.name,
                                  source=self.source, max_solutions=self.max_solutions)
        if "chain" not in changes and ("joints" in changes or self.joints is not None):
            kw["joints"] = self.joints
        else:
            kw["chain"] = self.chain
            if self.joints is not None:  # a DH arm given a general form: no longer labelled DH
                kw["convention"] = None
        kw.update(changes)
        return Arm(**kw)

    def released(self) -> Arm:
        """The same arm with every joint limit removed (``-inf, inf``)."""
        if self.joints is not None:
            joints = [replace(j, lower=-math.inf, upper=math.inf) for j in self.joints]
            return self.replace(joints=joints, name=self.name)
        return self.replace(chain=self.chain.with_limits(np.full(self.n, -math.inf), np.full(self.n, math.inf)))

    # ----------------------------------------------------------------- kinematics
    def _batch(self, Q: Any) -> tuple[np.ndarray, bool]:
        Q = np.asarray(Q, dtype=float)
        if Q.ndim == 1 and Q.shape[0] == self.n:
            return Q[None, :], True
        if Q.ndim == 2 and Q.shape[1] == self.n:
            return Q, False
        raise ShapeError(f"{self.name}: joint values have shape {Q.shape}, expected ({self.n},) or (k, {self.n})")

    def link_matrices(self, Q: np.ndarray) -> np.ndarray:
        """The link matrices ``L_i`` of a batch ``Q (k, n)`` (a DH arm's ``A_i``), laid out
        ``(n, k, 4, 4)``.
        """
        QT = Q.T
        theta = QT * self.revolute[:, None] + self._theta0 if self._pri_idx.size else QT + self._theta0
        A = np.cos(theta)[..., None, None] * self._Mc + np.sin(theta)[..., None, None] * self._Ms + self._M1
        if self._pri_idx.size:
            A += (QT * self.prismatic[:, None] + self._d0)[..., None, None] * self._Md
        return A

    def _frames_nk(self, Q: np.ndarray) -> np.ndarray:
        """Frames ``W_0, W_0 L_1, ..., W_0 L_1...L_n`` laid out ``(n + 1, k, 4, 4)`` (the DH
        frames ``0..n`` of a DH arm).
        """
        A = self.link_matrices(Q)
        F = np.empty((self.n + 1, Q.shape[0], 4, 4))
        F[0] = self._W0
        for i in range(self.n):  # the chain product: a loop over the few joints only
            np.matmul(F[i], A[i], out=F[i + 1])
        return F

    def _end(self, F: np.ndarray) -> np.ndarray:
        return F[-1] @ self._end_T if self._has_end else F[-1]

    def fk(self, Q: Any) -> np.ndarray:
        """End-effector pose: ``(n,) -> (4, 4)`` or ``(k, n) -> (k, 4, 4)``."""
        Q, single = self._batch(Q)
        T = self._end(self._frames_nk(Q))
        return T[0].copy() if single else T

    def frames(self, Q: Any) -> np.ndarray:
        """All frames ``W_0..W_n`` (a DH arm's frames ``0..n``) and the tool frame:
        ``(k, n + 2, 4, 4)`` (``(n + 2, 4, 4)`` for one).
        """
        Q, single = self._batch(Q)
        F = self._frames_nk(Q)
        out = np.concatenate([F, self._end(F)[None]]).transpose(1, 0, 2, 3)
        return out[0] if single else out

    def axes(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(T, Z, P)`` for a batch: end poses ``(k, 4, 4)``, joint axes ``z_i`` and points
        ``p_i`` on them ``(k, n, 3)``, in the base (world) frame.
        """
        F = self._frames_nk(Q)
        T = self._end(F)
        Fa = F[self._axis_frame]  # (n, k, 4, 4)
        if self._z_axes:  # the DH case: the axis is the frame's z column
            Z = Fa[:, :, :3, 2].transpose(1, 0, 2)
        else:
            Z = np.einsum("nkij,nj->kni", Fa[:, :, :3, :3], self._axes)
        P = Fa[:, :, :3, 3].transpose(1, 0, 2)
        return T, Z, P

    def fk_jacobian(self, Q: Any) -> tuple[np.ndarray, np.ndarray]:
        """End pose and geometric Jacobian ``(k, 6, n)`` (rows: linear velocity of the tool
        point, then angular velocity, both in the base frame).
        """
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

    def reach(self) -> float:
        """A bound on the distance from the base to the tool (lengths of the fixed transforms
        and prismatic strokes).
        """
        offset = self.chain.offset
        assert offset is not None  # (filled in by SerialChain.__post_init__)
        total = float(np.linalg.norm(self.chain.fixed[:, :3, 3], axis=1).sum())
        total += float(np.abs(offset[self.prismatic]).sum())
        total += float(np.linalg.norm(self.tool[:3, 3])) + float(np.linalg.norm(self.base[:3, 3]))
        stroke = np.maximum(np.abs(self.lower), np.abs(self.upper))[self.prismatic]
        return max(total + float(stroke[np.isfinite(stroke)].sum()), 1e-3)

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name, "dof": self.n, "convention": self.convention,
            "joints": "".join("R" if r else "P" for r in self.revolute),
            "limits": bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any()),
            "source": self.source,
        }

    def __repr__(self) -> str:
        kinds = "".join("R" if r else "P" for r in self.revolute)
        form = f"{self.convention} DH" if self.joints is not None else self.convention
        return f"<Arm {self.name!r} {kinds} {form}>"


def wrap_angle(x: Any) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    return np.mod(np.asarray(x) + math.pi, TWO_PI) - math.pi


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (numpy's ``np.cross`` costs several times more for
    the small arrays of kinematics).
    """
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
