"""MDFP: the modified DFP method of Yin, Wang & Wei (2011), Sec. 3, Steps 1-17."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, require_stop_rule, start_point
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping

from .quasi_newton import DFP_UPDATE, FixedStep, QuasiNewton


@dataclass(frozen=True)
class MDFPParams(Params):
    step: float | None = param(
        None, "lambda: the fixed step (Step 3); None: drawn once per run from U(0, 1)", low=0, low_open=True
    )
    gtol: float = param(1e-6, "epsilon: stop when ||g|| < epsilon (Steps 1, 8)", low=0, low_open=True)
    max_iter: int | None = param(10_000, "iteration cap (a safeguard: the paper has none); None: none", low=1)
    curvature: bool = param(True, "safeguard: skip the Step 13 update when p^T q <= 0 (Eq. 14)")
    project: bool = param(
        True,
        "safeguard: project x_(k+1) onto the bounds (a zero projected step resets H = I); "
        "off: leaving the box ends the run",
    )
    faithful: bool = param(False, "reproduce Steps 1-17 as printed: turns curvature and project off")


class MDFP(Algorithm[MDFPParams]):
    """Modified DFP with one fixed random step (Yin, Wang & Wei 2011, Steps 1-17, Eqs. 13-15).

    From ``x^(1)`` (Step 1) with ``H_1 = I`` (Step 2) and one step ``lambda`` drawn once per run
    from ``U(0, 1)`` or given (Step 3)::

        g_1 = grad f(x^(1))                          (Step 4)
        d^(k) = -H_k g_k                              (Steps 6, 14; Eq. 15)
        while ||g_k|| >= epsilon:                     (Steps 7-8, 15)
            x^(k+1) = x^(k) + lambda d^(k)            (Step 9, no line search)
            q^(k) = g_(k+1) - g_k,  p^(k) = x^(k+1) - x^(k)          (Steps 10-12)
            H_(k+1) = H_k + p p^T / (p^T q) - H_k q q^T H_k / (q^T H_k q)   (Step 13, Eq. 13)

    Each step costs one evaluation and one gradient call (``evaluator.value_and_grad``: the
    value keeps the best point and the trace right; the paper needs only the gradient).
    ``Result.nit`` of the stage is the number of steps ``k``, the paper's "Steps".

    Safeguards the paper does not state, on by default (``faithful=True`` turns the first two
    off to reproduce the printed algorithm):

    * ``curvature``: skip the update when ``p^T q <= 0`` (the curvature condition, Eq. 14) or
      ``q^T H q <= 0``, keeping ``H`` positive definite (Lemma 1 assumes it);
    * ``project``: project ``x^(k+1)`` onto the bounds (the shared policy). A projected step
      that does not move (``d`` points out of the box at a bound) resets ``H = I`` and tries
      again; if the steepest-descent step does not move either, the run ends as
      ``"stalled"`` (a stationary point of the box-constrained problem, or a corner). Without
      projection a step that leaves the box ends the run as ``"stalled"`` (the evaluator never
      evaluates outside the box; the paper's functions were evaluated anywhere);
    * ``max_iter``: an iteration cap, 10000 by default (a fixed ``lambda > 2`` need not
      converge: the paper says so of its Figs. 8-11; a cap ends such runs as ``"max_iter"``).
      It stays on with ``faithful=True``, as do the evaluation budget and the time limit; with
      ``max_iter=None`` a budget or a time limit is required;
    * a non-finite search direction ends the run with reason ``"nonfinite"`` in every mode
      (in the paper's Matlab loop ``NaN >= epsilon`` is false, so it would end there too).

    No start point: the box centre (see :func:`optframe.algorithm.start_point`);
    a population: its best point (chain option ``top=k`` refines several).

    Parameters
    ----------
    step : float or None
        ``lambda``; ``None`` draws it from ``U(0, 1)`` once per run (the paper's "random").
    gtol : float
        ``epsilon`` (paper: 1e-6).
    max_iter : int or None
        Iteration cap.
    curvature, project : bool
        Safeguards (see above).
    faithful : bool
        Steps 1-17 as printed (no curvature skip, no projection).
    """

    role = "local"
    stochastic = True
    needs_finite_bounds = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        p = self.params
        x0 = start_point(evaluator, start)
        lam = p.step if p.step is not None else draw_step(rng)
        cap = stopping.iteration_cap(p.max_iter)
        require_stop_rule(evaluator, self.name, cap)
        loop = QuasiNewton(
            update=DFP_UPDATE,
            step=FixedStep(lam, project=p.project and not p.faithful),
            gtol=stopping.gradient_tolerance(p.gtol),
            cap=cap,
            curvature=p.curvature and not p.faithful,
            restart=p.project and not p.faithful,
        )
        outcome = loop.run(evaluator, x0)
        outcome.message += f" (lambda = {lam:.6g})"
        return outcome


def draw_step(rng: np.random.Generator) -> float:
    """Step 3: ``lambda = rand(0, 1)``, from the open interval (a zero step would never move)."""
    lam = 0.0
    while lam == 0.0:
        lam = float(rng.random())
    return lam
