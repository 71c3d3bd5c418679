"""BFGS: the Broyden-Fletcher-Goldfarb-Shanno quasi-Newton method with a Wolfe line search."""

from __future__ import annotations

from dataclasses import dataclass

from .quasi_newton import BFGS_UPDATE, LineSearchMethod, LineSearchParams


@dataclass(frozen=True)
class BFGSParams(LineSearchParams):
    pass


class BFGS(LineSearchMethod[BFGSParams]):
    """BFGS quasi-Newton method with a strong-Wolfe line search, in a box.

    ``d = -H g``, a strong-Wolfe line search along ``d``
    (:class:`~optframe.algorithms.quasi_newton.WolfeLineSearch`) and the BFGS inverse update
    ``H_{k+1} = (I - rho p q^T) H_k (I - rho q p^T) + rho p p^T``, ``rho = 1 / (p^T q)``
    (Nocedal & Wright 2006, Eq. 6.17; the dual of the paper's Eq. 13), skipped when the
    curvature condition ``p^T q > 0`` (Eq. 14) fails. It shares its loop with MDFP and DFP
    (:class:`~optframe.algorithms.quasi_newton.QuasiNewton`).

    Bounds, stopping and the parameters (``gtol``, ``max_iter``, ``c1``, ``c2``, ``max_ls``,
    ``scale_h0``) are those of the shared driver,
    :func:`~optframe.algorithms.quasi_newton.run_line_search_method`; the class differs from
    its sibling only in its update object.
    """

    update = BFGS_UPDATE
