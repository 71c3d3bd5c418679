"""DFP: the Davidon-Fletcher-Powell quasi-Newton method with a Wolfe line search."""

from __future__ import annotations

from dataclasses import dataclass

from .quasi_newton import DFP_UPDATE, LineSearchMethod, LineSearchParams


@dataclass(frozen=True)
class DFPParams(LineSearchParams):
    pass


class DFP(LineSearchMethod[DFPParams]):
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
    :func:`~optframe.algorithms.quasi_newton.run_line_search_method`; the class differs from
    its sibling only in its update object.
    """

    update = DFP_UPDATE
