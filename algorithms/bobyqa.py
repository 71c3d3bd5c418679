"""BOBYQA (Powell 2009) as a local stage after ``>``: NLopt's LN_BOBYQA, first step sized to the box."""

from __future__ import annotations

from ._dfo import BoxSizedStep, BoxStepParams
from .peers.nlopt_plugins import LnBobyqa


class Bobyqa(BoxSizedStep, LnBobyqa):
    """BOBYQA: bounded trust-region method on quadratic models without derivatives (Powell 2009).

    NLopt's LN_BOBYQA from the best point handed over; ``maxeval`` caps the stage exactly;
    ``step`` sizes the first trust region to the box (a tenth of each range by default).
    """

    params_type = BoxStepParams
    params: BoxStepParams  # narrows LnBobyqa's parameters to this stage's own
