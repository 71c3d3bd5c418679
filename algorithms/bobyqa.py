"""BOBYQA (Powell 2009) as a local stage after ``>``: NLopt's LN_BOBYQA, first step sized to the box."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from optframe.evaluator import Evaluator
from optframe.params import param

from ._dfo import STEP_FRACTION, initial_step
from .peers.nlopt_plugins import LnBobyqa, NloptLocalParams


@dataclass(frozen=True)
class BobyqaParams(NloptLocalParams):
    step: float = param(STEP_FRACTION, "first trust-region radius as a fraction of each variable's range "
                                       "(used when initial_step is None and the box is finite)", low=0, low_open=True)


class Bobyqa(LnBobyqa):
    """BOBYQA: bounded trust-region method on quadratic models without derivatives (Powell 2009).

    NLopt's LN_BOBYQA from the best point handed over; ``maxeval`` caps the stage exactly;
    ``step`` sizes the first trust region to the box (a tenth of each range by default).
    """

    name = "bobyqa"
    params_type = BobyqaParams
    params: BobyqaParams  # narrows LnBobyqa's parameters to this stage's own

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        super()._configure(opt, ev)
        dx = initial_step(ev, self.params.step)
        if self.params.initial_step is None and dx is not None:
            opt.set_initial_step(dx)
