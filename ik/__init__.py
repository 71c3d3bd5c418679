"""Robot inverse kinematics: arms, the robot catalog, targets, the paper's IK objective and
``solve_ik``.

Yin, Wang and Wei (2011), Sec. 1 (the objective, Eqs. 1-4), Sec. 2.5 (the general 3R arm) and
Sec. 3.2 (the PUMA 560, Eqs. 16-17, Tables 4-5).

Registered problems ``ik:<robot>`` (``ik:puma560``, ``ik:ur5``, ...) build an
:class:`IKProblem`; the target is given by ``joints=[...]`` (rad, through FK), ``pose=[[...]]``,
or ``xyz=[...]`` with ``rot=[...]`` (9 numbers, row-major) or ``quat=[w, x, y, z]``
(``ik:urdf(file=..., tip=..., base=...)``: the same for a chain of a URDF file)
(``position_only=True``: any orientation at ``xyz``). Without
one, the paper's example pose (PUMA 560: theta = 15..65 deg; general 3R: 60, 70, 80 deg) or, for
the other robots, the configuration with every joint at 30 % of its sampling range.
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np

from .arm import Arm, Joint, SerialChain, wrap_angle
from .catalog import get_robot, list_robots, robot_names
from .objective import TOL_POS, TOL_ROT, IKProblem, OrientationMode, PoseError, PositionMode
from .solve import IKBatchResult, IKResult, IKSolution, IKSolver, solve_ik, solve_ik_batch
from .targets import RotationError, RotationProjectionWarning, Target, make_target

#: The paper's example configurations (degrees): Sec. 2.5 and Sec. 3.2 Example 2.
PAPER_JOINTS_DEG = {"general3r": [60.0, 70.0, 80.0], "puma560": [15.0, 25.0, 35.0, 45.0, 55.0, 65.0]}


def default_joints(arm: Arm) -> np.ndarray:
    """The paper's example configuration, or 30 % into each joint's sampling range."""
    if arm.name in PAPER_JOINTS_DEG:
        return np.radians(PAPER_JOINTS_DEG[arm.name])
    lo, hi = arm.sample_box()
    return lo + 0.3 * (hi - lo)


def _problem(
    arm: Arm,
    joints: Any = None,
    pose: Any = None,
    xyz: Any = None,
    rot: Any = None,
    quat: Any = None,
    release_limits: bool = False,
    position: PositionMode = "squared",
    orientation: OrientationMode = "paper",
    w_rot: float = 1.0,
    tol_pos: float = TOL_POS,
    tol_rot: float = TOL_ROT,
    position_only: bool = False,
) -> IKProblem:
    if joints is None and pose is None and xyz is None:
        joints = default_joints(arm)
    target = make_target(pose, position=xyz, rotation=rot, quaternion=quat, joints=joints, arm=arm)
    return IKProblem(
        arm,
        target,
        position=position,
        orientation=orientation,
        w_rot=w_rot,
        release_limits=release_limits,
        tol_pos=tol_pos,
        tol_rot=tol_rot,
        position_only=position_only,
    )


def _factory(robot: str):
    def make(
        joints: Any = None,
        pose: Any = None,
        xyz: Any = None,
        rot: Any = None,
        quat: Any = None,
        release_limits: bool = False,
        position: PositionMode = "squared",
        orientation: OrientationMode = "paper",
        w_rot: float = 1.0,
        tol_pos: float = TOL_POS,
        tol_rot: float = TOL_ROT,
        position_only: bool = False,
    ) -> IKProblem:
        return _problem(
            get_robot(robot),
            joints,
            pose,
            xyz,
            rot,
            quat,
            release_limits,
            position,
            orientation,
            w_rot,
            tol_pos,
            tol_rot,
            position_only,
        )

    make.__name__ = f"ik_{robot}"
    make.__doc__ = f"IK problem of the catalog robot {robot!r} (see optframe.ik)."
    return make


def ik_urdf(
    file: str,
    tip: str | None = None,
    base: str | None = None,
    continuous_limits: Any = None,
    joints: Any = None,
    pose: Any = None,
    xyz: Any = None,
    rot: Any = None,
    quat: Any = None,
    release_limits: bool = False,
    position: PositionMode = "squared",
    orientation: OrientationMode = "paper",
    w_rot: float = 1.0,
    tol_pos: float = TOL_POS,
    tol_rot: float = TOL_ROT,
    position_only: bool = False,
) -> IKProblem:
    """IK problem of the chain ``base`` -> ``tip`` of a URDF file (``ik:urdf(file=..., tip=...)``;
    a relative path is taken from the working directory). The target options are those of
    ``ik:<robot>``; without one, the configuration 30 % into each joint's sampling range.
    """
    return _problem(
        urdf_arm(file, base, tip, None if continuous_limits is None else tuple(continuous_limits)),
        joints,
        pose,
        xyz,
        rot,
        quat,
        release_limits,
        position,
        orientation,
        w_rot,
        tol_pos,
        tol_rot,
        position_only,
    )


def urdf_arm(file: str, base: str | None = None, tip: str | None = None, continuous_limits: Any = None) -> Arm:
    """``Arm.from_urdf`` of a file, parsed once per file version and chain (a study builds the
    problem once per run).
    """
    path = os.path.abspath(os.fspath(file))
    stamp = os.stat(path).st_mtime_ns if os.path.isfile(path) else None
    return _urdf_arm(path, stamp, base, tip, continuous_limits)


@functools.lru_cache(maxsize=32)
def _urdf_arm(path: str, stamp: int | None, base: str | None, tip: str | None, continuous_limits: Any) -> Arm:
    return Arm.from_urdf(path, base_link=base, tip_link=tip, continuous_limits=continuous_limits)


#: Registry family: ``ik:<robot>`` for every robot of the catalog.
FAMILY = {name: _factory(name) for name in robot_names()} | {"urdf": ik_urdf}

__all__ = [
    "Arm",
    "FAMILY",
    "IKBatchResult",
    "IKProblem",
    "IKResult",
    "IKSolution",
    "IKSolver",
    "Joint",
    "PAPER_JOINTS_DEG",
    "PoseError",
    "SerialChain",
    "RotationError",
    "RotationProjectionWarning",
    "TOL_POS",
    "TOL_ROT",
    "Target",
    "default_joints",
    "get_robot",
    "list_robots",
    "make_target",
    "robot_names",
    "solve_ik",
    "solve_ik_batch",
    "wrap_angle",
]
