"""Serial arms on one general kinematic form, of which standard and modified
Denavit-Hartenberg (and URDF, :mod:`.urdf`) are constructors; forward kinematics and the
geometric Jacobian, vectorised over many configurations at once.

The general form and the two DH conventions are in :mod:`.serial_chain` (``SerialChain``,
``Joint``, ``dh_chain``; re-exported here).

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
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np

from optframe.errors import ShapeError

from .serial_chain import TWO_PI, Joint, SerialChain, _as_transform, cross, dh_chain, geometric_jacobian, wrap_angle
from .urdf import arm_to_urdf, chain_from_urdf

if TYPE_CHECKING:
    from os import PathLike

__all__ = [
    "PRISMATIC_SAMPLE_RANGE",
    "TWO_PI",
    "Arm",
    "Joint",
    "SerialChain",
    "cross",
    "dh_chain",
    "geometric_jacobian",
    "wrap_angle",
]

#: Sampling half-range (m) for a prismatic joint without limits.
PRISMATIC_SAMPLE_RANGE = 1.0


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
        Standard DH (Paul; the paper) or modified DH (Craig). See :mod:`.serial_chain`.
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
    def from_urdf(
        cls,
        urdf: str | PathLike[str],
        base_link: str | None = None,
        tip_link: str | None = None,
        *,
        continuous_limits: Sequence[float] | None = None,
        base: Any = None,
        tool: Any = None,
        name: str | None = None,
    ) -> Arm:
        """An arm from a URDF file path or XML string (parsed by yourdfpy, see :mod:`.urdf`).

        Parameters
        ----------
        urdf : str or path-like
            A file path, or the XML text itself (a string starting with ``<``).
        base_link, tip_link : str, optional
            The chain's ends. Default: the root link, and the only leaf below the base (an error
            names the leaves when there are several).
        continuous_limits : (lo, hi), optional
            Limits (rad) for ``continuous`` joints; default none (periodic, see :mod:`.urdf`).
        base, tool : (4, 4) array_like, optional
            Extra transforms before the base link and after the tip link.
        name : str, optional
            Default: the robot's name in the URDF.
        """
        chain, robot, base_name, tip_name, label = chain_from_urdf(
            urdf, base_link, tip_link, continuous_limits=continuous_limits
        )
        return cls.from_chain(
            chain,
            convention="urdf",
            base=base,
            tool=tool,
            name=name or robot,
            source=f"{label}: chain {base_name} -> {tip_name}",
        )

    def to_urdf(self, name: str | None = None) -> str:
        """The arm as a URDF description (see :func:`.urdf.arm_to_urdf`)."""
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
        self._Mc = np.where(rev, Mc, 0.0)[:, None]  # (n, 1, 4, 4), broadcast over k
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
        kw: dict[str, Any] = dict(
            convention=self.convention,
            base=self.base,
            tool=self.tool,
            name=self.name,
            source=self.source,
            max_solutions=self.max_solutions,
        )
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
        A: np.ndarray = np.cos(theta)[..., None, None] * self._Mc + np.sin(theta)[..., None, None] * self._Ms + self._M1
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
        out: np.ndarray = F[-1] @ self._end_T if self._has_end else F[-1]
        return out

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
        frames: np.ndarray = out[0] if single else out
        return frames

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
        W: np.ndarray = np.array(Q, dtype=float)
        W[..., self.revolute] = wrap_angle(W[..., self.revolute])
        return W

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
        out: np.ndarray = lo + rng.random((k, self.n)) * (hi - lo)
        return out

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
            "name": self.name,
            "dof": self.n,
            "convention": self.convention,
            "joints": "".join("R" if r else "P" for r in self.revolute),
            "limits": bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any()),
            "source": self.source,
        }

    def __repr__(self) -> str:
        kinds = "".join("R" if r else "P" for r in self.revolute)
        form = f"{self.convention} DH" if self.joints is not None else self.convention
        return f"<Arm {self.name!r} {kinds} {form}>"
