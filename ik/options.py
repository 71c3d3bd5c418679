"""The options of one IK solve as one object: :class:`IKOptions`, shared by :func:`solve_ik`,
:func:`solve_ik_batch`, ``optframe ik`` and the ``ik:`` problem family.

Its fields are the one place for the defaults (``solve_ik``'s keyword defaults and the CLI's
are read from :data:`DEFAULT_OPTIONS`) and for the checks (each a one-line error naming the
bad value). The random seed and a first start ``x0`` stay arguments of the call: they belong
to one solve (a generator is consumed, a start is for one target), an options object to many.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from .arm import Arm
from .objective import TOL_POS, TOL_ROT, IKProblem, OrientationMode, PositionMode
from .solve_result import (
    DEFAULT_CHAIN_RESTARTS,
    DEFAULT_METHOD,
    DEFAULT_STARTS,
    check_count,
    check_objective,
    check_tolerance,
)
from .solver import IKSolver, _solver

#: The options of the objective an ``ik:`` problem (and a chain method) minimises and judges.
PROBLEM_OPTIONS = ("release_limits", "position", "orientation", "w_rot", "tol_pos", "tol_rot", "position_only")


@dataclass(frozen=True)
class IKOptions:
    """How to solve an IK target: method, tolerances, budgets, limits and the objective.

    Every value is checked when the object is made (a one-line error naming it); numbers are
    stored as the checked floats and ints.

    Attributes
    ----------
    method : str
        ``"auto"`` (default): the compiled multi-start Levenberg-Marquardt of :mod:`~optframe.ik.engine`.
        ``"analytic"``: every closed-form solution from EAIK (optional ``[ik]`` extra; standard-DH revolute arms it
        decomposes, e.g. PUMA 560, UR5), each re-checked by the arm's FK (see :mod:`.analytic`). Any other value is an
        optframe spec (``"lm"``, ``"em>lm"``, ``"em-mdfp-ik"``, ``"ccd"``, ...) run on an :class:`IKProblem` through
        the evaluator, restarted from new random points (local first stage) or new seeds (global first stage).
    tol_pos, tol_rot : float
        Success tolerances: position error (m) and orientation angle (rad), finite, positive (``tol_rot`` <= pi).
    restarts : int, optional
        Starts (``"auto"``; default 400) or chain runs (other methods; default 20), from 1 to ``MAX_RESTARTS``;
        never more are used (fewer than 8 shrink the default method's batch).
    all_solutions : bool
        Keep going after the first solution and return every distinct one (distinct after wrapping revolute
        angles), each with its errors. Only for arms with finitely many solutions: at most 6 joints (3 with
        ``position_only``); a redundant arm (iiwa14, Panda) is refused, as its solutions form a continuum.
    release_limits : bool
        Ignore the revolute joint limits (angles wrapped to ``[-pi, pi)``).
    max_time : float, optional
        Wall-time limit (s), positive.
    max_evals : int
        Evaluation budget of one chain run (other methods), at least 1.
    orientation, position, w_rot
        The objective of other methods (see :class:`IKProblem`): ``"frame"`` orientation (default), ``"paper"`` (Eq. 2).
    position_only : bool
        Reach the target's position with any orientation: no orientation term, ``tol_rot`` ignored (the angle is
        still reported, and ``tol_rot`` is kept unchecked as given). With ``all_solutions`` only for arms of at
        most 3 joints (a longer arm's solutions form a continuum).
    """

    method: str = DEFAULT_METHOD
    tol_pos: float = TOL_POS
    tol_rot: float = TOL_ROT
    restarts: int | None = None
    all_solutions: bool = False
    release_limits: bool = False
    max_time: float | None = None
    max_evals: int = 20_000
    orientation: OrientationMode = "frame"
    position: PositionMode = "squared"
    w_rot: float = 1.0
    position_only: bool = False

    def __post_init__(self) -> None:
        checked: dict[str, Any] = {"tol_pos": check_tolerance("tol_pos", self.tol_pos, "m")}
        if not self.position_only:
            checked["tol_rot"] = check_tolerance("tol_rot", self.tol_rot, "rad", upper=math.pi)
        if self.restarts is not None:
            checked["restarts"] = check_count("restarts", self.restarts)
        checked["max_evals"] = check_count("max_evals", self.max_evals, upper=10**9)
        if self.max_time is not None:
            checked["max_time"] = check_tolerance("max_time", self.max_time, "s", upper=math.inf)
        check_objective(self.position, self.orientation, self.w_rot, self.position_only)
        for name in ("all_solutions", "release_limits", "position_only"):
            checked[name] = bool(getattr(self, name))
        for name, value in checked.items():  # (frozen: the checked values replace the given ones once)
            object.__setattr__(self, name, value)

    @property
    def judged_tol_rot(self) -> float:
        """The angle tolerance a solution is judged by: ``tol_rot``, or infinite for position-only IK."""
        return math.inf if self.position_only else self.tol_rot

    @property
    def runs(self) -> int:
        """``restarts``, or its default: starts of the default method, chain runs of another."""
        if self.restarts is not None:
            return self.restarts
        return DEFAULT_STARTS if self.method == DEFAULT_METHOD else DEFAULT_CHAIN_RESTARTS

    def solver(self, arm: Arm) -> IKSolver:
        """The cached default-method solver of ``arm`` for these options."""
        # The keywords in this order: the solver cache keys on them (and knows the default key).
        return _solver(
            arm,
            release_limits=self.release_limits,
            tol_pos=self.tol_pos,
            tol_rot=self.judged_tol_rot,
            restarts=DEFAULT_STARTS if self.restarts is None else self.restarts,
            position_only=self.position_only,
        )

    def problem(self, arm: Arm, target: Any) -> IKProblem:
        """The :class:`IKProblem` of ``target`` with these objective options (:data:`PROBLEM_OPTIONS`)."""
        return IKProblem(
            arm,
            target,
            position=self.position,
            orientation=self.orientation,
            w_rot=self.w_rot,
            release_limits=self.release_limits,
            tol_pos=self.tol_pos,
            tol_rot=self.judged_tol_rot,
            position_only=self.position_only,
        )

    def check_many_targets(self, x0: Any = None) -> None:
        """Refuse what a batch of targets cannot do: another method, all solutions, a start, a time limit."""
        if self.method != DEFAULT_METHOD or self.all_solutions or x0 is not None or self.max_time is not None:
            raise ValueError(
                "many targets (a (k, 4, 4) array) are solved by method='auto' for one solution each, "
                "without all_solutions, x0 or max_time"
            )


#: The defaults: ``solve_ik``'s keyword defaults, the CLI's and (but for the orientation term,
#: see :data:`optframe.ik.FAMILY_OPTIONS`) the ``ik:`` family's.
DEFAULT_OPTIONS = IKOptions()

#: The names of the fields, in their order.
OPTION_NAMES = tuple(f.name for f in fields(IKOptions))


def resolve_options(options: IKOptions | None, keywords: dict[str, Any]) -> IKOptions:
    """The options of a call: ``options`` when given, else the ones the keywords make.

    With ``options``, a keyword away from its default would be silently outvoted (or would
    silently win): that is an error naming it.
    """
    if options is None:
        return IKOptions(**keywords)
    if not isinstance(options, IKOptions):
        raise TypeError(f"options must be an IKOptions, got {type(options).__name__}")
    for name, value in keywords.items():
        if not _is_default(value, getattr(DEFAULT_OPTIONS, name)):
            raise ValueError(f"give {name} in options or as a keyword, not both (got {name}={value!r} and options)")
    return options


def _is_default(value: Any, default: Any) -> bool:
    """Whether a keyword was left at (or given as) its default; an array is not one."""
    if value is default:
        return True
    try:
        return bool(value == default)
    except (TypeError, ValueError):  # (an array compares elementwise)
        return False
