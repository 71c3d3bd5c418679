"""IK targets: a desired end-effector pose ``(P_d, R_d)`` (paper Sec. 1, Fig. 1).

A target comes from a 4x4 pose, a position with a rotation matrix, a position with a unit
quaternion ``(w, x, y, z)``, or joint values through forward kinematics.

Printed rotations (the paper's are rounded to 3 or 4 decimals and so are not orthonormal) are
projected onto the nearest rotation in the Frobenius norm (``U V^T`` from the SVD ``R = U S V^T``)
with a :class:`RotationProjectionWarning` saying how far off the matrix was. A matrix with
``det < 0`` (a reflection) or farther than ``max_deviation`` from every rotation is an error.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from optframe.errors import OptframeError, ShapeError

if TYPE_CHECKING:
    from .arm import Arm

#: Deviations (max |R - R_proj| element) below this are float noise: projected silently.
SILENT_DEVIATION = 1e-9
#: Deviations above this mean the matrix is not a (rounded) rotation: an error.
MAX_DEVIATION = 0.05


class RotationError(OptframeError, ValueError):
    """A matrix or quaternion that is no rotation (det < 0, or far from orthonormal)."""


class RotationProjectionWarning(UserWarning):
    """A nearly orthonormal rotation (e.g. printed to 3 decimals) was projected onto SO(3)."""


@dataclass(frozen=True)
class Target:
    """A desired pose: ``T`` is a 4x4 homogeneous transform with an exact rotation block.

    ``deviation`` records how far the given rotation was from the one used (0 when exact).
    """

    T: np.ndarray
    deviation: float = 0.0

    @property
    def position(self) -> np.ndarray:
        """``P_d``, shape ``(3,)``."""
        out: np.ndarray = self.T[:3, 3].copy()
        return out

    @property
    def rotation(self) -> np.ndarray:
        """``R_d = [d_1, d_2, d_3]`` (columns are the desired x, y, z axes)."""
        out: np.ndarray = self.T[:3, :3].copy()
        return out

    def __repr__(self) -> str:
        p = np.array2string(self.T[:3, 3], precision=4)
        return f"Target(position={p}, rotation=...)"


def nearest_rotation(
    R: Any, *, max_deviation: float = MAX_DEVIATION, what: str = "rotation"
) -> tuple[np.ndarray, float]:
    """The rotation nearest to ``R`` (Frobenius norm) and the deviation ``max |R - R_proj|``.

    Raises
    ------
    RotationError
        If ``det(R) <= 0`` or the deviation exceeds ``max_deviation``.
    """
    R = np.array(R, dtype=float)
    if R.shape != (3, 3):
        raise ShapeError(f"{what} must be 3x3, got shape {R.shape}")
    if not np.isfinite(R).all():
        raise RotationError(f"{what} has non-finite entries")
    det = _det3(R)
    if det <= 0:
        raise RotationError(f"{what} is no rotation: det = {det:.6g} (a reflection or singular matrix)")
    if float(np.abs(R.T @ R - _EYE3).max()) <= 1e-13:  # already orthonormal to rounding: no SVD
        return R, 0.0
    U, s, Vt = np.linalg.svd(R)
    Rp = U @ Vt
    deviation = float(np.max(np.abs(R - Rp)))
    if deviation > max_deviation:
        raise RotationError(
            f"{what} is too far from orthonormal to be a rounded rotation: max |R - R_nearest| = "
            f"{deviation:.3g} > {max_deviation:g} (singular values {s.min():.4g}..{s.max():.4g})"
        )
    if deviation > SILENT_DEVIATION:
        warnings.warn(
            f"{what} is not orthonormal (max |R - R_nearest| = {deviation:.3g}, singular values "
            f"{s.min():.6g}..{s.max():.6g}); projected onto the nearest rotation (SVD)",
            RotationProjectionWarning,
            stacklevel=3,
        )
        return Rp, deviation
    return Rp, deviation


_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def _det3(R: np.ndarray) -> float:
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    value: float = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return value


def quaternion_to_rotation(quat: Any, *, max_deviation: float = MAX_DEVIATION) -> tuple[np.ndarray, float]:
    """Rotation matrix of a quaternion ``(w, x, y, z)``; a non-unit one is normalised (with a
    warning when ``|norm - 1| > 1e-9``; an error when it exceeds ``max_deviation``).
    """
    q = np.array(quat, dtype=float).reshape(-1)
    if q.shape != (4,):
        raise ShapeError(f"a quaternion has 4 components (w, x, y, z), got {q.size}")
    norm = float(np.linalg.norm(q))
    if not math.isfinite(norm) or norm == 0.0:
        raise RotationError(f"quaternion {q.tolist()} has no direction (norm {norm})")
    off = abs(norm - 1.0)
    if off > max_deviation:
        raise RotationError(f"quaternion {q.tolist()} is far from unit (norm {norm:.6g})")
    if off > SILENT_DEVIATION:
        warnings.warn(f"quaternion norm is {norm:.9g}, not 1; normalised", RotationProjectionWarning, stacklevel=3)
    w, x, y, z = q / norm
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return R, off


def make_target(
    pose: Any = None,
    *,
    position: Any = None,
    rotation: Any = None,
    quaternion: Any = None,
    joints: Any = None,
    arm: Arm | None = None,
    max_deviation: float = MAX_DEVIATION,
) -> Target:
    """Build a :class:`Target` from exactly one description.

    Parameters
    ----------
    pose : (4, 4) array_like, optional
        Homogeneous transform (its rotation block is projected if needed).
    position : (3,) array_like, optional
        ``P_d``, with ``rotation`` (3x3, columns ``d_1, d_2, d_3``) or ``quaternion``
        ``(w, x, y, z)``; without either, the orientation is the identity.
    joints : (n,) array_like, optional
        Joint values; the target is ``arm.fk(joints)`` (needs ``arm``).
    max_deviation : float
        Largest ``max |R - R_nearest|`` accepted as a rounded rotation.
    """
    given = [k for k, v in (("pose", pose), ("position", position), ("joints", joints)) if v is not None]
    if len(given) != 1:
        raise ValueError(
            f"give exactly one of pose, position (+ rotation or quaternion) or joints; got {given or 'none'}"
        )
    if (rotation is not None or quaternion is not None) and position is None:
        raise ValueError("rotation and quaternion go with position")
    if rotation is not None and quaternion is not None:
        raise ValueError("give rotation or quaternion, not both")
    if joints is not None:
        if arm is None:
            raise ValueError("a target from joint values needs the arm")
        q = np.asarray(joints, dtype=float)
        if not np.isfinite(q).all():
            raise ValueError(f"joint values must be finite, got {q.tolist()}")
        return Target(_frozen(arm.fk(q)))
    if pose is not None:
        T = np.array(pose, dtype=float)
        if T.shape != (4, 4):
            hint = " (for joint values pass {'joints': q} or make_target(joints=q, arm=arm))" if T.ndim == 1 else ""
            raise ShapeError(f"pose must be 4x4, got shape {T.shape}{hint}")
        if np.abs(T[3] - _LAST_ROW).max() > 1e-12:
            raise ValueError(f"pose's last row must be [0, 0, 0, 1], got {T[3].tolist()}")
        R, dev = nearest_rotation(T[:3, :3], max_deviation=max_deviation, what="pose rotation")
        p = T[:3, 3]
    else:
        p = np.array(position, dtype=float).reshape(-1)
        R, dev = _orientation(rotation, quaternion, max_deviation)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ShapeError(f"position must be 3 finite numbers, got {np.asarray(p).tolist()}")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return Target(_frozen(T), dev)


def _orientation(rotation: Any, quaternion: Any, max_deviation: float) -> tuple[np.ndarray, float]:
    """The rotation (and its deviation) of a target given by position: from the quaternion,
    the rotation matrix, or the identity.
    """
    if quaternion is not None:
        return quaternion_to_rotation(quaternion, max_deviation=max_deviation)
    if rotation is not None:
        rot = np.asarray(rotation, dtype=float)
        rot = rot.reshape(3, 3) if rot.size == 9 else rot  # 9 numbers: row-major R11..R33
        return nearest_rotation(rot, max_deviation=max_deviation)
    return np.eye(3), 0.0


def as_target(target: Any, arm: Arm | None = None) -> Target:
    """A :class:`Target` from a Target, a 4x4 pose, or a ``(position, rotation)`` pair."""
    if isinstance(target, Target):
        return target
    if isinstance(target, dict):
        return make_target(arm=arm, **target)
    if isinstance(target, tuple) and len(target) == 2:
        return make_target(position=target[0], rotation=target[1])
    return make_target(np.asarray(target, dtype=float))


def _frozen(T: np.ndarray) -> np.ndarray:
    T = np.array(T, dtype=float)
    T.setflags(write=False)
    return T


def rotation_angle(Rd: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Angle of ``R_d^T R`` (rad), accurate near 0: ``atan2(|vee(M - M^T)| / 2, (tr M - 1) / 2)``.

    Broadcasts over leading axes; ``arccos((tr - 1) / 2)`` alone would lose half the digits
    near a solution (an error of 1e-9 rad would read as about 1e-8).
    """
    M = np.swapaxes(Rd, -1, -2) @ R
    lx = M[..., 2, 1] - M[..., 1, 2]
    ly = M[..., 0, 2] - M[..., 2, 0]
    lz = M[..., 1, 0] - M[..., 0, 1]
    tr = M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2]
    out: np.ndarray = np.arctan2(0.5 * np.sqrt(lx * lx + ly * ly + lz * lz), 0.5 * (tr - 1.0))
    return out
