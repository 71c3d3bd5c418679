"""What the derivative-free local stages (bobyqa, newuoa, sbplx, cobyqa, powell) share.

They refine the best point handed over by the previous stage (or the given ``x0``; without
either, the box centre), so ``em>bobyqa`` or ``(cma>bobyqa(memory=True))*`` compose like any
local stage. Their first step is sized to the box, not to the start point (NLopt's heuristic
uses the start point's magnitude, which is 0 at many optima and so tiny), and their own
evaluation cap ``maxeval`` is exact: every call they make is one evaluation the run's
evaluator counts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from optframe.evaluator import Evaluator
from optframe.params import param

from .peers.nlopt_plugins import NloptLocal, NloptLocalParams

#: The default first step as a fraction of each variable's range: a tenth, as COBYQA's and
#: BOBYQA's documentation advise ("one tenth of the greatest expected change").
STEP_FRACTION = 0.1


def initial_step(ev: Evaluator, fraction: float) -> np.ndarray | None:
    """``fraction`` of each variable's range, or ``None`` when the box is not finite."""
    width = ev.upper - ev.lower
    if not np.all(np.isfinite(width)):
        return None
    return np.where(width > 0, fraction * width, 1.0)


@dataclass(frozen=True)
class BoxStepParams(NloptLocalParams):
    """NLopt local parameters plus the first step as a fraction of the box."""

    step: float = param(
        STEP_FRACTION,
        "first step (trust-region radius or simplex size) as a fraction of each "
        "variable's range (used when initial_step is None and the box is finite)",
        low=0,
        low_open=True,
    )


class BoxSizedStep(NloptLocal):
    """Mixin for the NLopt local stages (``class Bobyqa(BoxSizedStep, LnBobyqa)``): the first step
    is ``params.step`` of each range unless ``initial_step`` is given or the box is infinite.
    """

    params: Any  # a BoxStepParams (each stage narrows it to its own subclass)

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        super()._configure(opt, ev)
        dx = initial_step(ev, self.params.step)
        if self.params.initial_step is None and dx is not None:
            opt.set_initial_step(dx)
