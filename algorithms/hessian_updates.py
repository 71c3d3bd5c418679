"""Inverse-Hessian update rules of the quasi-Newton loop, as objects (in the spirit of scipy's
``HessianUpdateStrategy``): DFP (Yin, Wang & Wei 2011, Eq. 13; Step 13 of MDFP) and BFGS
(Nocedal & Wright 2006, Eq. 6.17).
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np


def dfp_from(H: np.ndarray, p: np.ndarray, Hq: np.ndarray, pq: float, qHq: float) -> np.ndarray:
    """DFP inverse-Hessian update, Eq. 13 (Step 13 of MDFP), from ``Hq = H q``, ``p^T q``, ``q^T H q``.

    ``H_{k+1} = H_k + p p^T / (p^T q) - H_k q q^T H_k / (q^T H_k q)``.
    """
    updated: np.ndarray = H + p[:, None] * (p / pq) - Hq[:, None] * (Hq / qHq)
    return updated


def bfgs_from(H: np.ndarray, p: np.ndarray, Hq: np.ndarray, pq: float, qHq: float) -> np.ndarray:
    """BFGS inverse-Hessian update (Nocedal & Wright 2006, Eq. 6.17), from ``Hq``, ``p^T q``, ``q^T H q``.

    ``H_{k+1} = (I - rho p q^T) H_k (I - rho q p^T) + rho p p^T`` with ``rho = 1 / (p^T q)``,
    expanded to ``H + (rho + rho^2 q^T H q) p p^T - rho (p (Hq)^T + Hq p^T)``.
    """
    rho = np.float64(1.0) / pq  # numpy division: p^T q = 0 gives inf (faithful mode), not an exception
    cross = p[:, None] * (Hq * rho)
    updated: np.ndarray = H + p[:, None] * (p * (rho + rho * rho * qHq)) - cross - cross.T
    return updated


def dfp_update(H: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Eq. 13: ``H + p p^T / (p^T q) - H q q^T H / (q^T H q)`` (no safeguard)."""
    Hq = H @ q
    return dfp_from(H, p, Hq, p @ q, q @ Hq)


def bfgs_update(H: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The BFGS inverse update (no safeguard); see :func:`bfgs_from`."""
    Hq = H @ q
    return bfgs_from(H, p, Hq, p @ q, q @ Hq)


class InverseHessianUpdate(abc.ABC):
    """An inverse-Hessian update rule, ``H_{k+1}`` from ``H_k``, the step ``p`` and the gradient
    change ``q`` (the role of scipy's ``HessianUpdateStrategy``; the loop keeps ``H``).

    :meth:`apply` takes the ingredients the loop has already computed for its safeguards
    (``Hq = H q``, ``p^T q``, ``q^T H q``), so each product is formed once.
    """

    name: ClassVar[str]

    @abc.abstractmethod
    def apply(self, H: np.ndarray, p: np.ndarray, Hq: np.ndarray, pq: float, qHq: float) -> np.ndarray:
        """``H_{k+1}`` from ``H``, ``p``, ``Hq = H q``, ``p^T q`` and ``q^T H q``."""

    def update(self, H: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``H_{k+1}`` from ``H``, ``p`` and ``q`` (no safeguard)."""
        Hq = H @ q
        return self.apply(H, p, Hq, p @ q, q @ Hq)

    def __repr__(self) -> str:
        return f"<{self.name} inverse-Hessian update>"


class DFPUpdate(InverseHessianUpdate):
    """The DFP update of Eq. 13 (Step 13 of MDFP): :func:`dfp_from`."""

    name = "dfp"

    def apply(self, H: np.ndarray, p: np.ndarray, Hq: np.ndarray, pq: float, qHq: float) -> np.ndarray:
        return dfp_from(H, p, Hq, pq, qHq)


class BFGSUpdate(InverseHessianUpdate):
    """The BFGS inverse update (Nocedal & Wright 2006, Eq. 6.17): :func:`bfgs_from`."""

    name = "bfgs"

    def apply(self, H: np.ndarray, p: np.ndarray, Hq: np.ndarray, pq: float, qHq: float) -> np.ndarray:
        return bfgs_from(H, p, Hq, pq, qHq)


DFP_UPDATE = DFPUpdate()
BFGS_UPDATE = BFGSUpdate()
#: The updates by name (a shorthand accepted by :class:`QuasiNewton`).
UPDATES: dict[str, InverseHessianUpdate] = {u.name: u for u in (DFP_UPDATE, BFGS_UPDATE)}
