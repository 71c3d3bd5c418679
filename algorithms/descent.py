"""``descent``: L-BFGS-B on forward differences, then BOBYQA where the gradient steps fail.

A local stage for a problem that gives no gradient and does not say whether it is smooth.
Quasi-Newton on finite differences is the fastest local method on a smooth function (a few
dozen evaluations on a quadratic); on a kinked, noisy or flat one its line search fails within
a few steps. So the stage runs L-BFGS-B first (Byrd, Lu, Nocedal & Zhu 1995, scipy's
forward differences) and, unless it ended at a point where the projected gradient vanishes
(``gtol``: a smooth local minimum, nothing a derivative-free method would improve), hands its
best point to BOBYQA (Powell 2009), which needs no derivatives and copes with kinks and noise.
This is the switch-on-failure rule of hybrid local solvers (e.g. NLopt's and MATLAB's advice to
move to a derivative-free method when a gradient method stalls), not a tuned constant.

L-BFGS-B keeps scipy's defaults. Its relative-decrease test (``ftol``) can stop it at a gap of
about ``1e-9 |f|``, far above an absolute target when ``f*`` is large; that stop is not ``gtol``,
so BOBYQA then polishes the rest.

It is a composite stage (two stage results in ``Result.stages``). The chain options
``budget``/``memory`` do not apply to composites, so the stage has its own: ``cap`` (the
evaluations of both parts together: BOBYQA gets what L-BFGS-B left) and ``remember`` (basin
memory for the L-BFGS-B start, as the chain option ``memory=True``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Outcome, Start
from optframe.chain import Chain, CompositeStage, RunContext, build_chain, run_items
from optframe.params import Params, param
from optframe.result import Result


@dataclass(frozen=True)
class DescentParams(Params):
    cap: int | None = param(
        None,
        "evaluations the stage may spend, both parts together (None: no cap of its own; the run's budget ends it)",
        low=1,
    )
    remember: bool = param(
        True,
        "basin memory: skip the stage when its start lies near a start or end point "
        "of an earlier local search at least as good (optframe.basins)",
    )


class Descent(CompositeStage[DescentParams]):
    """L-BFGS-B on forward differences, then BOBYQA from its best point unless its gradient vanished."""

    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def _part(self, name: str, memory: bool, cap: int | None) -> Chain:
        """The stage ``name`` as a one-stage chain with the chain options ``budget`` and ``memory``."""
        opts = ", ".join(o for o in (f"budget={cap}" if cap else "", "memory=True" if memory else "") if o)
        return build_chain(f"{name}({opts})" if opts else name)

    def run_in(
        self, run: RunContext, start: Start, rng: np.random.Generator
    ) -> tuple[Outcome | None, list[Result], bool]:
        cap = self.params.cap
        outcome, results, stopped, handed = run_items(
            self._part("scipy:lbfgsb", self.params.remember, cap), run, start, rng
        )
        last = results[-1] if results else None
        left = None if cap is None or last is None else cap - last.nfev
        if stopped or last is None or last.nfev == 0 or last.stop_reason == "gtol" or left == 0:
            return outcome, results, stopped  # done, skipped (a known basin), at a smooth minimum or out of budget
        outcome, more, stopped, _ = run_items(self._part("bobyqa", False, left), run, handed, rng)
        return outcome, results + more, stopped
