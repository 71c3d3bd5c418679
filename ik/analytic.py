"""Closed-form IK through EAIK (analytic IK by subproblem decomposition; the optional ``[ik]``
extra): ``solve_ik(..., method="analytic")``.

EAIK solves the arms whose joint axes decompose into its subproblems (spherical wrist, three
parallel axes, ...: the PUMA 560 and the UR5 of the catalog) and returns every solution. Its
least-squares flag marks exact solutions at the stretched elbow as approximate (issue 13), so
the flag is not used: every solution is re-checked by this project's FK (:meth:`Arm.fk`) and
kept when its position and angle errors are within the tolerances (and inside the limits,
revolute angles moved by whole turns, unless they are released).
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .arm import Arm

_robots: weakref.WeakKeyDictionary[Arm, Any] = weakref.WeakKeyDictionary()


def eaik_robot(arm: Arm) -> Any:
    """The EAIK ``DhRobot`` of a standard-DH all-revolute arm, its FK checked against the arm's
    (offsets, base and tool are handled by :func:`analytic_solutions`).
    """
    if arm in _robots:
        return _robots[arm]
    try:
        from eaik.IK_DH import DhRobot
    except ImportError:
        raise ImportError("method='analytic' needs EAIK: pip install 'optframe[ik]'") from None
    if arm.joints is None or arm.convention != "standard" or not arm.revolute.all():
        raise ValueError(
            f"method='analytic' needs a standard-DH arm of revolute joints; {arm.name} is "
            f"{arm.describe()['joints']} {arm.convention}"
        )
    J = arm.joints
    bot = DhRobot(np.array([j.alpha for j in J]), np.array([j.a for j in J]), np.array([j.d for j in J]))
    if not bot.hasKnownDecomposition():
        raise ValueError(
            f"method='analytic': EAIK has no closed form for {arm.name} (kinematic family {bot.getKinematicFamily()!r})"
        )
    offsets = np.array([j.theta for j in J])
    Q = arm.random_configurations(np.random.default_rng(0), 4)
    for q in Q:  # EAIK's DH chain is the arm's without base, tool and offsets
        T = np.linalg.solve(arm.base, arm.fk(q)) @ np.linalg.inv(arm.tool)
        if np.abs(bot.fwdKin(q + offsets) - T).max() > 1e-9:
            raise ValueError(f"method='analytic': EAIK's model of {arm.name} does not match its FK")
    _robots[arm] = bot
    return bot


def analytic_solutions(arm: Arm, T: np.ndarray) -> np.ndarray:
    """Every candidate EAIK returns for the pose ``T`` (4x4), as the arm's joint values
    ``(s, n)`` (unchecked: see :func:`optframe.ik.solve.solve_ik`).
    """
    bot = eaik_robot(arm)
    assert arm.joints is not None  # (eaik_robot refuses arms without DH rows)
    offsets = np.array([j.theta for j in arm.joints])
    Tdh = np.linalg.solve(arm.base, T) @ np.linalg.inv(arm.tool)
    sol = bot.IK(np.ascontiguousarray(Tdh))
    Q = np.array(sol.Q, dtype=float).reshape(-1, arm.n)
    Q = Q[np.isfinite(Q).all(axis=1)] - offsets
    out: np.ndarray = np.mod(Q + math.pi, 2 * math.pi) - math.pi
    return out
