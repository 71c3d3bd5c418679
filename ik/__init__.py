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
import inspect
import os
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from .arm import Arm, Joint, SerialChain, wrap_angle
from .catalog import get_robot, list_robots, robot_names
from .objective import TOL_POS, TOL_ROT, IKProblem, PoseError
from .options import PROBLEM_OPTIONS, IKOptions
from .solve import IKBatchResult, IKResult, IKSolution, IKSolver, solve_ik, solve_ik_batch
from .targets import RotationError, RotationProjectionWarning, Target, make_target

#: The paper's example configurations (degrees): Sec. 2.5 and Sec. 3.2 Example 2.
PAPER_JOINTS_DEG = {"general3r": [60.0, 70.0, 80.0], "puma560": [15.0, 25.0, 35.0, 45.0, 55.0, 65.0]}


def default_joints(arm: Arm) -> np.ndarray:
    """The paper's example configuration, or 30 % into each joint's sampling range."""
    if arm.name in PAPER_JOINTS_DEG:
        return np.radians(PAPER_JOINTS_DEG[arm.name])
    lo, hi = arm.sample_box()
    out: np.ndarray = lo + 0.3 * (hi - lo)
    return out


#: The ``ik:`` family's defaults: :class:`IKOptions`', with the paper's orientation term (Eq. 2)
#: where ``solve_ik`` uses "frame".
FAMILY_OPTIONS = IKOptions(orientation="paper")

#: The target keywords of an ``ik:`` spec (see the module docstring).
TARGET_KEYWORDS = ("joints", "pose", "xyz", "rot", "quat")


class ProblemFactory:
    """A factory of the ``ik:`` family: an arm from its own keywords, a target from
    :data:`TARGET_KEYWORDS` and the objective from :data:`~.options.PROBLEM_OPTIONS` (keyword-only,
    defaults :data:`FAMILY_OPTIONS`). Its signature, which the registry binds a spec to and
    ``optframe list problems`` shows, is built from those, so the defaults live in one place.

    Parameters
    ----------
    make_arm : callable
        The arm from the factory's own keywords.
    arm_keywords : dict
        Those keywords and their defaults (:data:`REQUIRED` for none).
    name, doc : str
        The factory's ``__name__`` and ``__doc__``.
    """

    def __init__(self, make_arm: Callable[..., Arm], arm_keywords: dict[str, Any], name: str, doc: str) -> None:
        self._make_arm = make_arm
        self._arm_keywords = tuple(arm_keywords)
        self.__name__ = name
        self.__doc__ = doc
        leading = arm_keywords | dict.fromkeys(TARGET_KEYWORDS)
        self.__signature__ = inspect.Signature(
            [inspect.Parameter(k, _POSITIONAL, default=v) for k, v in leading.items()]
            + [inspect.Parameter(k, _KEYWORD, default=getattr(FAMILY_OPTIONS, k)) for k in PROBLEM_OPTIONS]
        )

    def __call__(self, *args: Any, **kwargs: Any) -> IKProblem:
        """The problem of a spec's arguments (a bad keyword is named, as for a function)."""
        values = self.__signature__.bind(*args, **kwargs)
        values.apply_defaults()
        given = values.arguments
        arm = self._make_arm(**{k: given[k] for k in self._arm_keywords})
        joints, pose, xyz, rot, quat = (given[k] for k in TARGET_KEYWORDS)
        if joints is None and pose is None and xyz is None:
            joints = default_joints(arm)
        target = make_target(pose, position=xyz, rotation=rot, quaternion=quat, joints=joints, arm=arm)
        return replace(FAMILY_OPTIONS, **{k: given[k] for k in PROBLEM_OPTIONS}).problem(arm, target)

    def __repr__(self) -> str:
        return f"<ik problem factory {self.__name__}{self.__signature__}>"


#: An arm keyword without a default (``ik:urdf``'s ``file``).
REQUIRED = inspect.Parameter.empty
_POSITIONAL, _KEYWORD = inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY


def _factory(robot: str) -> ProblemFactory:
    return ProblemFactory(
        lambda: get_robot(robot), {}, f"ik_{robot}", f"IK problem of the catalog robot {robot!r} (see optframe.ik)."
    )


def _chain_arm(file: str, tip: str | None, base: str | None, continuous_limits: Any) -> Arm:
    return urdf_arm(file, base, tip, None if continuous_limits is None else tuple(continuous_limits))


#: ``ik:urdf(file=..., tip=..., base=...)``.
ik_urdf = ProblemFactory(
    _chain_arm,
    {"file": REQUIRED, "tip": None, "base": None, "continuous_limits": None},
    "ik_urdf",
    """IK problem of the chain ``base`` -> ``tip`` of a URDF file (``ik:urdf(file=..., tip=...)``;
    a relative path is taken from the working directory). The target options are those of
    ``ik:<robot>``; without one, the configuration 30 % into each joint's sampling range.
    """,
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
    "FAMILY_OPTIONS",
    "IKBatchResult",
    "IKOptions",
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
