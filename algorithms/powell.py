"""Powell's conjugate-direction method as a local stage after ``>``, with tolerances for 1e-8 accuracy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from optframe.params import param
from optframe.result import Stopping

from .peers._common import Projected
from .peers.scipy_local import Powell as ScipyPowell
from .peers.scipy_local import PowellParams as ScipyPowellParams


@dataclass(frozen=True)
class PowellParams(ScipyPowellParams):
    xtol: float = param(1e-8, "line-search tolerance on x", low=0, low_open=True)
    ftol: float = param(1e-12, "relative tolerance on f between iterations", low=0, low_open=True)
    maxeval: int | None = param(None, "the stage's own evaluation cap (None: only the run's budget)", low=1)


class Powell(ScipyPowell):
    """Powell (1964): line searches along a set of conjugate directions, bounded (scipy).

    The peer ``scipy:powell`` with scipy's loose defaults (1e-4) tightened so that a refined
    optimum is accurate to about 1e-8 in f; the first directions are the coordinate axes, and
    on a finite box each bounded line search spans the whole range, which finds the global
    minimum along the axis of a separable function. ``maxeval`` caps the stage exactly.
    """

    params_type = PowellParams
    params: PowellParams  # narrows ScipyPowell's parameters to this stage's own

    def _options(self, obj: Projected, stopping: Stopping) -> dict[str, Any]:
        options = super()._options(obj, stopping)
        if self.params.maxeval is not None:
            options["maxfev"] = self.params.maxeval
        return options
