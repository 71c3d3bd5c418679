"""COBYQA (Ragonneau 2022; scipy's ``method="COBYQA"``) as a local stage after ``>``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from optframe.algorithm import Start, start_point
from optframe.params import param
from optframe.result import Stopping

from ._dfo import STEP_FRACTION
from .peers._common import Projected
from .peers.scipy_base import ScipyAlgorithm
from .peers.scipy_local import LocalParams


@dataclass(frozen=True)
class CobyqaParams(LocalParams):
    maxeval: int | None = param(None, "the stage's own evaluation cap (None: only the run's budget)", low=1)
    step: float = param(
        STEP_FRACTION, "first trust-region radius as a fraction of each variable's range", low=0, low_open=True
    )
    final_radius: float = param(1e-8, "final trust-region radius (in the box scaled to [-1, 1])", low=0, low_open=True)


class Cobyqa(ScipyAlgorithm[CobyqaParams]):
    """COBYQA: derivative-free trust-region SQP on quadratic models (Ragonneau 2022), from scipy.

    Refines the best point handed over; variables are scaled to [-1, 1] by the bounds when they
    are finite (scipy's ``scale=True``), so ``step`` is a fraction of each range. ``maxeval``
    caps the stage exactly (scipy's ``maxfev``; every call is one counted evaluation). Stops as
    ``xtol`` (the trust region shrank to ``final_radius``), ``target``, ``max_iter`` or
    ``stalled``.
    """

    role = "local"
    needs_finite_bounds = False

    def _solve(self, obj: Projected, start: Start, rng: np.random.Generator, stopping: Stopping) -> Any:
        from scipy.optimize import minimize

        p = self.params
        x0 = start_point(obj.ev, start)
        finite = bool(np.all(np.isfinite(obj.lower)) and np.all(np.isfinite(obj.upper)))
        options: dict[str, Any] = {
            "scale": finite,
            "initial_tr_radius": 2 * p.step if finite else 1.0,
            "final_tr_radius": p.final_radius,
            "maxfev": p.maxeval or 2**31 - 1,
        }
        cap = stopping.iteration_cap(p.max_iter)
        if cap is not None:
            options["maxiter"] = cap
        return minimize(
            obj.fun, x0, method="COBYQA", bounds=self.bounds(obj), options=options, callback=self.iterate(obj)
        )

    def _reason(self, res: Any) -> str:
        # scipy's COBYQA status: 0 radius, 1 target, 5 maxfev, 6 maxiter; others are failures
        return {0: "xtol", 1: "target", 5: "budget", 6: "max_iter"}.get(int(res.status), "stalled")
