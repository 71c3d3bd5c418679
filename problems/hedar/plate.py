"""Plate-shaped Hedar functions: Booth, Matyas, Power Sum and Zakharov.

All are polynomials, so every gradient exists everywhere.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from ._base import HedarProblem


class Booth(HedarProblem):
    r"""Booth function (Hedar ``booth.m``), n = 2, on :math:`[-10, 10]^2`.

    .. math:: f(x) = (x_1 + 2x_2 - 7)^2 + (2x_1 + x_2 - 5)^2

    :math:`x^* = (1, 3)`, :math:`f^* = 0` (Table 2 of the paper).
    """

    hedar_id = "booth"
    family = "plate"

    @staticmethod
    def _residuals_of(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return X[:, 0] + 2 * X[:, 1] - 7, 2 * X[:, 0] + X[:, 1] - 5

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        r1, r2 = self._residuals_of(X)
        return r1 * r1 + r2 * r2

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        r1, r2 = self._residuals_of(X)
        return np.column_stack([2 * r1 + 4 * r2, 4 * r1 + 2 * r2])


class Matyas(HedarProblem):
    r"""Matyas function (Hedar ``matyas.m``), n = 2, on :math:`[-10, 10]^2`.

    .. math:: f(x) = 0.26(x_1^2 + x_2^2) - 0.48x_1x_2

    :math:`x^* = (0, 0)`, :math:`f^* = 0`.
    """

    hedar_id = "matyas"
    family = "plate"

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        return 0.26 * (x1 * x1 + x2 * x2) - 0.48 * x1 * x2

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        return np.column_stack([0.52 * x1 - 0.48 * x2, 0.52 * x2 - 0.48 * x1])


class PowerSum(HedarProblem):
    r"""Power Sum function (Hedar ``power.m``), n = 4, on :math:`[0, n]^n = [0, 4]^4`.

    .. math:: f(x) = \sum_{k=1}^n \Big[\Big(\sum_{j=1}^n x_j^k\Big) - b_k\Big]^2,
              \qquad b = (8, 18, 44, 114)

    Hedar writes "n variables" but gives ``b`` only for n = 4, so n = 4 is the only dimension.
    The minimisers are the 12 permutations of (1, 2, 2, 3) (power sums 8, 18, 44, 114),
    :math:`f^* = 0`; Hedar's printed :math:`x^* = (1, 2, 3, 4)` is wrong (f = 60884 there).

    Gradient: :math:`\partial f/\partial x_j = \sum_k 2 r_k\,k\,x_j^{k-1}` with :math:`r_k`
    the bracket.
    """

    hedar_id = "power_sum"
    family = "plate"

    def _brackets(self, X: np.ndarray) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """Yield ``(k, x^(k-1), r_k)`` for k = 1..n (loop over the dimension, not the points)."""
        power = np.ones_like(X)
        for k, b in enumerate(np.asarray(self.constants["b"]), start=1):  # (the constants' type admits floats)
            previous, power = power, power * X
            yield k, previous, power.sum(axis=1) - b

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        f = np.zeros(X.shape[0])
        for _, _, r in self._brackets(X):
            f += r * r
        return f

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        G = np.zeros_like(X)
        for k, previous, r in self._brackets(X):
            G += (2.0 * k) * r[:, None] * previous
        return G


class Zakharov(HedarProblem):
    r"""Zakharov function (Hedar ``zakh.m``), any n >= 1, on :math:`[-5, 10]^n`.

    .. math:: f(x) = \sum_{i=1}^n x_i^2 + L^2 + L^4, \qquad L = \sum_{i=1}^n 0.5\,i\,x_i

    :math:`x^* = 0`, :math:`f^* = 0`. Gradient: :math:`2x_i + (2L + 4L^3)\,0.5\,i`.
    """

    hedar_id = "zakharov"
    family = "plate"

    def _setup(self) -> None:
        self._w = 0.5 * np.arange(1.0, self.n + 1)

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        L2 = np.einsum("ij,j->i", X, self._w) ** 2
        return np.einsum("ij,ij->i", X, X) + L2 + L2 * L2

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        L = np.einsum("ij,j->i", X, self._w)
        return 2.0 * X + (2.0 * L + 4.0 * L**3)[:, None] * self._w
