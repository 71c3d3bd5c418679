"""DFP: the Davidon-Fletcher-Powell quasi-Newton method with a Wolfe line search."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start
from optframe.evaluator import Evaluator
from optframe.result import Stopping

from .quasi_newton import LineSearchParams, run_line_search_method


@dataclass(frozen=True)
class DFPParams(LineSearchParams):
    pass


class DFP(Algorithm):
    """Davidon-Fletcher-Powell quasi-Newton method with a strong-Wolfe line search, in a box.

    The standard DFP (Yin, Wang & Wei 2011, Eqs. 9-14): ``d = -H g``, a strong-Wolfe line
    search along ``d`` (:class:`~optframe.algorithms.quasi_newton.WolfeLineSearch`), and the
    inverse-Hessian update of Eq. 13,
    ``H_{k+1} = H_k + p p^T / (p^T q) - H_k q q^T H_k / (q^T H_k q)``, skipped when the
    curvature condition ``p^T q > 0`` (Eq. 14) fails. It shares its loop with MDFP and BFGS
    (:class:`~optframe.algorithms.quasi_newton.QuasiNewton`); unlike MDFP, its step length
    comes from the line search.

    Bounds, stopping and the parameters (``gtol``, ``max_iter``, ``c1``, ``c2``, ``max_ls``,
    ``scale_h0``) are those of the shared driver,
    :func:`~optframe.algorithms.quasi_newton.run_line_search_method`.
    """

    name = "dfp"
    Params = DFPParams
    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        return run_line_search_method(self.name, "dfp", self.params, evaluator, start, stopping)
