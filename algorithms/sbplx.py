"""Subplex (Rowan 1990) as a local stage after ``>``: NLopt's LN_SBPLX, first step sized to the box."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from optframe.evaluator import Evaluator
from optframe.params import param

from ._dfo import STEP_FRACTION, initial_step
from .peers.nlopt_plugins import LnSbplx, NloptLocalParams


@dataclass(frozen=True)
class SbplxParams(NloptLocalParams):
    step: float = param(STEP_FRACTION, "first simplex step as a fraction of each variable's range "
                                       "(used when initial_step is None and the box is finite)", low=0, low_open=True)


class Sbplx(LnSbplx):
    """Subplex: Nelder-Mead on a sequence of subspaces (Rowan 1990); robust on non-smooth functions.

    NLopt's LN_SBPLX from the best point handed over; ``maxeval`` caps the stage exactly;
    ``step`` sizes the first simplex to the box (a tenth of each range by default).
    """

    name = "sbplx"
    params_type = SbplxParams
    params: SbplxParams  # narrows LnSbplx's parameters to this stage's own

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        super()._configure(opt, ev)
        dx = initial_step(ev, self.params.step)
        if self.params.initial_step is None and dx is not None:
            opt.set_initial_step(dx)
