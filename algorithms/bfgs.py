"""BFGS: the Broyden-Fletcher-Goldfarb-Shanno quasi-Newton method with a Wolfe line search."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start
from optframe.evaluator import Evaluator
from optframe.result import Stopping

from .quasi_newton import LineSearchParams, run_line_search_method


@dataclass(frozen=True)
class BFGSParams(LineSearchParams):
    pass


class BFGS(Algorithm):
    """BFGS quasi-Newton method with a strong-Wolfe line search, in a box.

    ``d = -H g``, a strong-Wolfe line search along ``d``
    (:class:`~optframe.algorithms.quasi_newton.WolfeLineSearch`) and the BFGS inverse update
    ``H_{k+1} = (I - rho p q^T) H_k (I - rho q p^T) + rho p p^T``, ``rho = 1 / (p^T q)``
    (Nocedal & Wright 2006, Eq. 6.17; the dual of the paper's Eq. 13), skipped when the
    curvature condition ``p^T q > 0`` (Eq. 14) fails. It shares its loop with MDFP and DFP
    (:class:`~optframe.algorithms.quasi_newton.QuasiNewton`).

    Bounds, stopping and the parameters (``gtol``, ``max_iter``, ``c1``, ``c2``, ``max_ls``,
    ``scale_h0``) are those of the shared driver,
    :func:`~optframe.algorithms.quasi_newton.run_line_search_method`.
    """

    name = "bfgs"
    Params = BFGSParams
    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        return run_line_search_method(self.name, "bfgs", self.params, evaluator, start, stopping)
