"""NEWUOA (Powell 2006) with bounds as a local stage after ``>``.

NLopt's LN_NEWUOA_BOUND, first step sized to the box.
"""

from __future__ import annotations

from ._dfo import BoxSizedStep, BoxStepParams
from .peers.nlopt_plugins import LnNewuoa


class Newuoa(BoxSizedStep, LnNewuoa):
    """NEWUOA: trust-region method on quadratic models without derivatives (Powell 2006), bounded.

    NLopt's LN_NEWUOA_BOUND from the best point handed over; ``maxeval`` caps the stage exactly;
    ``step`` sizes the first trust region to the box (a tenth of each range by default).
    """

    params_type = BoxStepParams
    params: BoxStepParams  # narrows LnNewuoa's parameters to this stage's own
