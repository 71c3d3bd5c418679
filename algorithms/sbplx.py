"""Subplex (Rowan 1990) as a local stage after ``>``: NLopt's LN_SBPLX, first step sized to the box."""

from __future__ import annotations

from ._dfo import BoxSizedStep, BoxStepParams
from .peers.nlopt_plugins import LnSbplx


class Sbplx(BoxSizedStep, LnSbplx):
    """Subplex: Nelder-Mead on a sequence of subspaces (Rowan 1990); robust on non-smooth functions.

    NLopt's LN_SBPLX from the best point handed over; ``maxeval`` caps the stage exactly;
    ``step`` sizes the first simplex to the box (a tenth of each range by default).
    """

    params_type = BoxStepParams
    params: BoxStepParams  # narrows LnSbplx's parameters to this stage's own
