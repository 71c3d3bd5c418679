"""The general serial-chain form (:class:`SerialChain`), the DH rows (:class:`Joint`) and their
conversion to it (:func:`dh_chain`), and the small geometry the kinematics share (rigid
transforms, angle wrapping, the cross product and the geometric Jacobian of the numpy FK of
:class:`~.arm.Arm`).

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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from optframe.errors import ShapeError

TWO_PI = 2.0 * math.pi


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
    transform: np.ndarray = T
    return transform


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
    array: np.ndarray = a
    return array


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
        for field_name, value in (
            ("fixed", fixed),
            ("axis", axis),
            ("revolute", rev),
            ("offset", offset),
            ("lower", lower),
            ("upper", upper),
        ):
            object.__setattr__(self, field_name, _readonly(value, value.dtype))
        object.__setattr__(self, "names", names)

    @property
    def n(self) -> int:
        """Number of joints."""
        count: int = self.axis.shape[0]
        return count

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
        if convention == "standard":  # A_i = Rz(theta) Tz(d) . Tx(a) Rx(alpha): motion, then F_{i+1}
            fixed[i + 1] = (_trans(z=dz) if j.revolute else rz) @ _trans(x=j.a) @ _rot_x(ca, sa)
        else:  # A_i = Rx(alpha) Tx(a) . Rz(theta) Tz(d): F_i, then motion
            fixed[i] = _rot_x(ca, sa) @ _trans(x=j.a) @ (_trans(z=dz) if j.revolute else rz)
    return SerialChain(
        fixed=fixed,
        axis=np.tile([0.0, 0.0, 1.0], (n, 1)),
        revolute=np.array([j.revolute for j in joints]),
        offset=np.array([j.theta if j.revolute else j.d for j in joints]),
        lower=np.array([j.lower for j in joints]),
        upper=np.array([j.upper for j in joints]),
        names=tuple(j.name or f"q{i + 1}" for i, j in enumerate(joints)),
    )


def wrap_angle(x: Any) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    out: np.ndarray = np.mod(np.asarray(x) + math.pi, TWO_PI) - math.pi
    return out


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
    out: np.ndarray = np.concatenate([Jv, Jw], axis=2).transpose(0, 2, 1)
    return out
