"""The shared base of the scipy.optimize wrappers.

A wrapper hands scipy the evaluator's projected objective (:class:`~._common.Projected`), marks
each of scipy's iterations with ``evaluator.iteration()`` through scipy's ``callback``, and maps
scipy's own reason for stopping onto :data:`optframe.result.STOP_REASONS`. It never traps the
evaluator's :class:`~optframe.errors.StopRun` signals: scipy does not swallow exceptions from
the objective or the callback, so the budget (or target, time, callback) stops the solver and the
chain driver turns the signal into a Result with the best point seen.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, require_stop_rule
from optframe.evaluator import Evaluator
from optframe.params import Params
from optframe.result import Stopping

from ._common import Projected

#: An evaluation cap that never binds before the evaluator's budget (scipy's C codes take an int).
UNCAPPED = 2**31 - 1

#: How a wrapper gets gradients when the problem has no analytic one.
FdChoice = Literal["scipy", "evaluator"]
FD_DOC = (
    "finite differences when the problem has no analytic gradient: 'scipy' (scipy's own "
    "forward differences) or 'evaluator' (the evaluator's counted central differences)"
)


SP = TypeVar("SP", bound=Params)


class ScipyAlgorithm(Algorithm[SP]):
    """Base class: subclasses implement :meth:`_solve` (call scipy) and :meth:`_reason`."""

    stochastic: ClassVar[bool] = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        res = self._solve(Projected(evaluator), start, rng, stopping)
        population, values = self._population(res)
        return Outcome(self._reason(res), message_of(res), population, values)

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        """Run the scipy solver on ``obj`` and return its ``OptimizeResult``."""
        raise NotImplementedError

    def _reason(self, res: Any) -> str:
        """The optframe stop reason for scipy's result (its ``success`` flag is not used)."""
        raise NotImplementedError

    def _population(self, res: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Points (and values) to hand to the next stage; none by default."""
        return None, None

    # ----------------------------------------------------------------- plumbing
    @staticmethod
    def bounds(obj: Projected) -> Any:
        from scipy.optimize import Bounds

        return Bounds(obj.lower, obj.upper)

    def cap(self, obj: Projected, stopping: Stopping, own: int | None) -> int:
        """The iteration cap to give scipy: the stage's own lowered by the run's ``max_iter``;
        without either, unbounded (then a budget or time limit must end the run).
        """
        cap = stopping.iteration_cap(own)
        if cap is None:
            require_stop_rule(obj.ev, f"{self.name} with max_iter=None")
            return UNCAPPED
        return cap

    @staticmethod
    def iterate(obj: Projected) -> Callable[..., None]:
        """A scipy callback that marks one iteration (and lets the evaluator's stop signals out)."""
        ev = obj.ev

        def callback(*args: Any, **kwargs: Any) -> None:
            ev.iteration()

        return callback

    @staticmethod
    def fused(obj: Projected, fd: str) -> tuple[Callable[..., Any], bool | None]:
        """``(fun, jac)`` for :func:`scipy.optimize.minimize`: the fused value-and-gradient call
        when the problem has a gradient (or ``fd='evaluator'``), else the value and scipy's differences.
        """
        if obj.ev.has_gradient or fd == "evaluator":
            return obj.fun_and_grad, True
        return obj.fun, None

    @staticmethod
    def separate(obj: Projected, fd: str) -> Callable[..., Any] | None:
        """A separate gradient callable (for solvers that also call the objective alone), or None."""
        if obj.ev.has_gradient or fd == "evaluator":
            return obj.grad
        return None


def message_of(res: Any) -> str:
    """scipy's message (a string, or a list of them for dual annealing and basin-hopping)."""
    msg = res.get("message", "")
    if isinstance(msg, (list, tuple)):
        return "; ".join(str(m) for m in msg)
    return str(msg)
