"""Serial chains from URDF (the chain from a base link to a tip link, on the general form of
:mod:`.serial_chain`; :meth:`.arm.Arm.from_urdf` makes it an arm) and arms written as URDF.
This module needs only the general form: :mod:`.arm` imports it, not the other way round.

The description is parsed by `yourdfpy <https://github.com/clemense/yourdfpy>`_ (the optional
extra ``optframe[urdf]``): a maintained, pure-Python URDF model that reads a file or a string
and, with ``load_meshes=False`` and no scene graph, touches no mesh file (a description whose
``package://`` meshes are not installed still loads). optframe only walks its joint list.

URDF semantics (ROS URDF specification, ``<joint>``)
----------------------------------------------------
The child link's frame is ``T_parent . origin . M(q)``, with ``origin`` from ``xyz`` and
``rpy`` (fixed-axis roll about x, then pitch about y, then yaw about z: ``R = Rz(y) Ry(p)
Rx(r)``) and the motion ``M(q)`` about (``revolute``, ``continuous``) or along (``prismatic``)
``axis``, expressed in the joint frame (default ``1 0 0``; normalised). That is exactly the
general form's ``F_i M_i``: the origin of a moving joint, with the origins of the fixed joints
before it multiplied in, is ``F_i``; the fixed joints after the last moving joint make the tip
``F_{n+1}``.

Joint kinds
-----------
``revolute`` and ``prismatic`` take their ``<limit lower upper>``; ``continuous`` joints have
no limits: they are unlimited revolute joints, which the solvers treat as periodic (solved on
``[-pi, pi]`` with wrapping; returned angles lie in ``[-pi, pi)``), unless
``continuous_limits=(lo, hi)`` gives them limits. ``fixed`` joints are folded into the
neighbouring transforms. ``floating`` and ``planar`` joints (not one-variable joints) and
``mimic`` joints (coupled variables) are refused with an error naming the joint.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from optframe.errors import OptframeError, suggest

from .serial_chain import SerialChain

if TYPE_CHECKING:  # (arm_to_urdf reads an Arm's attributes: arm.py imports this module)
    from .arm import Arm

#: The joint kinds a serial chain takes, and what each becomes.
MOVING = {"revolute", "continuous", "prismatic"}


class URDFError(OptframeError, ValueError):
    """A URDF that cannot be read as a serial chain (one line, naming what is wrong)."""


class MissingDependencyError(OptframeError, ImportError):
    """The optional URDF parser is not installed."""


def _load(urdf: Any) -> tuple[Any, str]:
    """The yourdfpy model of a file path or an XML string, and a label for messages."""
    try:
        import yourdfpy
        from lxml import etree
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise MissingDependencyError("URDF support needs yourdfpy: pip install 'optframe[urdf]'") from None
    text = urdf if isinstance(urdf, str) and urdf.lstrip().startswith("<") else None
    if text is None:
        path = os.fspath(urdf)
        if not os.path.isfile(path):
            raise URDFError(f"URDF file {path!r} does not exist (give a path or the XML text)")
        label = path
        with open(path, "rb") as fh:
            data = fh.read()
    else:
        label, data = "URDF string", text.encode()
    try:
        root = etree.fromstring(data)
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"{label}: not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"{label}: the root element is <{root.tag}>, a URDF's is <robot>")
    try:
        model = yourdfpy.URDF.load(
            io.BytesIO(data),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy's own errors: name them in one line
        raise URDFError(f"{label}: yourdfpy cannot read it: {type(exc).__name__}: {exc}") from None
    return model.robot, label


def _parents(robot: Any, label: str) -> dict[str, Any]:
    """The joint above each link; a link below two joints closes a loop (not a tree)."""
    parents: dict[str, Any] = {}
    for joint in robot.joints:
        if joint.child in parents:
            raise URDFError(
                f"{label}: closed chain: link {joint.child!r} is the child of joints "
                f"{parents[joint.child].name!r} and {joint.name!r} (a URDF is a tree)"
            )
        parents[joint.child] = joint
    return parents


def _path(robot: Any, parents: dict[str, Any], base: str, tip: str, label: str) -> list[Any]:
    """The joints from ``base`` down to ``tip``, in order."""
    joints, link, seen = [], tip, {tip}
    while link != base:
        if link not in parents:
            raise URDFError(
                f"{label}: tip link {tip!r} is not below base link {base!r} (its chain to the root ends at {link!r})"
            )
        joint = parents[link]
        joints.append(joint)
        link = joint.parent
        if link in seen:
            raise URDFError(f"{label}: closed chain: link {link!r} is its own ancestor")
        seen.add(link)
    return joints[::-1]


def _choose_links(
    robot: Any, parents: dict[str, Any], base: str | None, tip: str | None, label: str
) -> tuple[str, str]:
    names = [link.name for link in robot.links]
    for role, link in (("base_link", base), ("tip_link", tip)):
        if link is not None and link not in names:
            raise URDFError(f"{label}: {role}: " + suggest(link, names, "link"))
    if base is None:
        roots = [n for n in names if n not in parents]
        if len(roots) != 1:
            raise URDFError(f"{label}: give base_link: the links {roots} have no parent joint")
        base = roots[0]
    if tip is None:
        below = [n for n in names if n != base and _is_below(parents, n, base)]
        has_child = {parents[n].parent for n in below}
        leaves = [n for n in below if n not in has_child]
        if len(leaves) != 1:
            raise URDFError(f"{label}: give tip_link: the links below {base!r} end in {len(leaves)} leaves {leaves}")
        tip = leaves[0]
    return base, tip


def _is_below(parents: dict[str, Any], link: str, base: str) -> bool:
    seen = set()
    while link in parents and link not in seen:
        seen.add(link)
        link = parents[link].parent
        if link == base:
            return True
    return False


def _limits(joint: Any, kind: str, continuous_limits: Sequence[float] | None, label: str) -> tuple[float, float]:
    if kind == "continuous":
        if continuous_limits is None:
            return -math.inf, math.inf
        lo, hi = (float(v) for v in continuous_limits)
        return lo, hi
    limit = joint.limit
    if limit is None:
        raise URDFError(f"{label}: joint {joint.name!r} ({kind}) has no <limit> (the URDF specification requires one)")
    # The specification's defaults for absent attributes are 0.
    lo = 0.0 if limit.lower is None else float(limit.lower)
    hi = 0.0 if limit.upper is None else float(limit.upper)
    if not (lo < hi):
        raise URDFError(
            f"{label}: joint {joint.name!r} ({kind}) has the empty range [{lo:g}, {hi:g}] "
            "(lower and upper missing or equal: make it a fixed joint)"
        )
    return lo, hi


def chain_from_urdf(
    urdf: Any,
    base_link: str | None = None,
    tip_link: str | None = None,
    *,
    continuous_limits: Sequence[float] | None = None,
) -> tuple[SerialChain, str, str, str, str]:
    """The general form of the chain ``base_link`` -> ``tip_link`` of a URDF.

    Returns
    -------
    chain, robot name, base link, tip link, label (file path or "URDF string")
    """
    robot, label = _load(urdf)
    if continuous_limits is not None:
        lo, hi = (float(v) for v in continuous_limits)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise URDFError(f"continuous_limits must be two finite values lo < hi, got {list(continuous_limits)}")
    parents = _parents(robot, label)
    base, tip = _choose_links(robot, parents, base_link, tip_link, label)
    chain = _general_form(_path(robot, parents, base, tip, label), continuous_limits, label)
    if chain is None:
        raise URDFError(f"{label}: no moving joint between base link {base!r} and tip link {tip!r}")
    return chain, robot.name or "urdf", base, tip, label


def _general_form(path: list[Any], continuous_limits: Sequence[float] | None, label: str) -> SerialChain | None:
    """The :class:`SerialChain` of the joints of a path (fixed joints folded into the moving
    joints' ``F``), or None when no joint moves.
    """
    fixed, axes, revolute, lower, upper, names = [], [], [], [], [], []
    pending = np.eye(4)  # fixed transforms since the last moving joint
    for joint in path:
        origin = _joint_origin(joint, label)
        if joint.type == "fixed":
            pending = pending @ origin
            continue
        axes.append(_unit_axis(joint, label))
        lo, hi = _limits(joint, joint.type, continuous_limits, label)
        fixed.append(pending @ origin)
        pending = np.eye(4)
        revolute.append(joint.type != "prismatic")
        lower.append(lo)
        upper.append(hi)
        names.append(joint.name)
    if not names:
        return None
    fixed.append(pending)
    return SerialChain(
        fixed=np.array(fixed),
        axis=np.array(axes),
        revolute=np.array(revolute, dtype=bool),
        lower=np.array(lower),
        upper=np.array(upper),
        names=tuple(names),
    )


def _joint_origin(joint: Any, label: str) -> np.ndarray:
    """A joint's origin transform, after refusing what a serial chain cannot take (a coupled
    or a multi-variable joint).
    """
    if joint.mimic is not None:
        raise URDFError(
            f"{label}: joint {joint.name!r} mimics {joint.mimic.joint!r}: coupled joints are not "
            "supported (make it fixed, or a joint of its own)"
        )
    origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
    if joint.type != "fixed" and joint.type not in MOVING:
        raise URDFError(
            f"{label}: joint {joint.name!r} is {joint.type}: a serial chain takes revolute, continuous, "
            "prismatic and fixed joints"
        )
    return origin


def _unit_axis(joint: Any, label: str) -> np.ndarray:
    """A moving joint's axis, normalised (URDF's default ``1 0 0``)."""
    axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if not (norm > 1e-12 and math.isfinite(norm)):
        raise URDFError(f"{label}: joint {joint.name!r} has the axis {axis.tolist()} (not a direction)")
    out: np.ndarray = axis / norm
    return out


# ----------------------------------------------------------------- writing
def rpy_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """URDF ``rpy`` of a rotation: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Yaw and pitch come from the first column; roll from what is left,
    ``Rx(roll) = Ry(pitch)^T Rz(yaw)^T R``, so rounding in the first two (and the gimbal case
    ``cos(pitch) = 0``, where yaw is taken as 0) is absorbed by the third.
    """
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    yaw = math.atan2(R[1, 0], R[0, 0]) if math.hypot(R[0, 0], R[1, 0]) > 1e-12 else 0.0
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rzy = Rz @ Ry
    M = Rzy.T @ R
    return math.atan2(M[2, 1], M[1, 1]), pitch, yaw


def _origin(T: np.ndarray) -> str:
    r, p, y = rpy_from_rotation(T[:3, :3])
    xyz = " ".join(repr(float(v)) for v in T[:3, 3])
    return f'<origin xyz="{xyz}" rpy="{r!r} {p!r} {y!r}"/>'


def _fixed_joint(name: str, parent: str, child: str, T: np.ndarray) -> str:
    return f'  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>{_origin(T)}</joint>'


def arm_to_urdf(arm: Arm, *, name: str | None = None) -> str:
    """A URDF description of ``arm`` (links ``link0 .. link<n>``, ``tip``, ``tool``; values
    printed to 17 digits, so reading it back gives the same FK to ~1e-15).

    A joint's offset becomes part of its origin (URDF has none: ``M(q + o) = M(o) M(q)`` about
    one axis); the base is the origin of the first joint (a fixed joint from ``world``), the
    tip and the tool fixed joints after the last. An unlimited revolute joint is written as
    ``continuous``; an unlimited prismatic joint cannot be written (URDF requires its limits).
    """
    ch = arm.chain
    offset = ch.offset
    assert offset is not None  # (filled in by SerialChain.__post_init__)
    lines = [f'<robot name="{name or arm.name}">', '  <link name="world"/>']
    lines += [f'  <link name="link{i}"/>' for i in range(ch.n + 1)] + ['  <link name="tip"/>', '  <link name="tool"/>']
    lines.append(_fixed_joint("base", "world", "link0", arm.base))
    for i in range(ch.n):
        theta = offset[i]
        motion = np.eye(4)
        u = ch.axis[i]
        if ch.revolute[i]:
            K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
            motion[:3, :3] = np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)
        else:
            motion[:3, 3] = theta * u
        lo, hi = float(arm.lower[i]), float(arm.upper[i])
        unlimited = not (math.isfinite(lo) and math.isfinite(hi))
        if unlimited and not ch.revolute[i]:
            raise ValueError(f"{arm.name}: prismatic joint {ch.names[i]!r} has no limits, which URDF requires")
        kind = "continuous" if ch.revolute[i] and unlimited else ("revolute" if ch.revolute[i] else "prismatic")
        limit = "" if kind == "continuous" else f'<limit lower="{lo!r}" upper="{hi!r}" effort="0" velocity="0"/>'
        axis = " ".join(repr(float(v)) for v in u)
        lines.append(
            f'  <joint name="{ch.names[i]}" type="{kind}"><parent link="link{i}"/><child link="link{i + 1}"/>'
            f'{_origin(ch.fixed[i] @ motion)}<axis xyz="{axis}"/>{limit}</joint>'
        )
    lines.append(_fixed_joint("tip", f"link{ch.n}", "tip", ch.fixed[-1]))
    lines.append(_fixed_joint("tool", "tip", "tool", arm.tool))
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
