"""Valley-shaped Hedar functions: Hump (shifted six-hump camel back), Dixon & Price, Rosenbrock.

All are polynomials, so every gradient exists everywhere.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._base import HedarProblem


class Hump(HedarProblem):
    r"""Hump function (Hedar ``hump.m``): the six-hump camel back shifted by 1.0316285.

    n = 2, on :math:`[-5, 5]^2`.

    .. math:: f(x) = 1.0316285 + 4x_1^2 - 2.1x_1^4 + \tfrac13 x_1^6 + x_1x_2 - 4x_2^2 + 4x_2^4

    Hedar's shift makes the printed optimum 0, but the exact minimum of Hedar's function is
    :math:`f^* = 1.0316285 - 1.0316284534898776 = 4.651012\ldots\times10^{-8}`, at
    :math:`x^* = \pm(0.0898420131, -0.7126564030)`. (The unshifted camel used by other
    libraries has :math:`f^* = -1.0316284534898776`.)
    """

    hedar_id = "hump"
    family = "valley"

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        a, b = x1 * x1, x2 * x2
        return self.constants["shift"] + a * (4.0 - 2.1 * a + a * a / 3.0) + x1 * x2 + b * (4.0 * b - 4.0)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        a = x1 * x1
        g1 = x1 * (8.0 - 8.4 * a + 2.0 * a * a) + x2
        g2 = x1 + x2 * (16.0 * x2 * x2 - 8.0)
        return np.column_stack([g1, g2])


class DixonPrice(HedarProblem):
    r"""Dixon & Price function (Hedar ``dp.m``), any n >= 2, on :math:`[-10, 10]^n`.

    .. math:: f(x) = (x_1 - 1)^2 + \sum_{i=2}^n i\,(2x_i^2 - x_{i-1})^2

    :math:`f^* = 0` at :math:`x^*_i = 2^{-(2^i - 2)/2^i}`; the sign of :math:`x_n` is free, so
    there are two minimisers. Hedar's MATLAB default n = 25 is the registry default.
    """

    hedar_id = "dixon_price"
    family = "valley"

    def _setup(self) -> None:
        self._i = np.arange(2.0, self.n + 1)

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        i = np.arange(1.0, n + 1)
        x = 2.0 ** (-(2.0**i - 2.0) / 2.0**i)
        flipped = x.copy()
        flipped[-1] = -flipped[-1]
        return 0.0, [x, flipped]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        d = 2.0 * X[:, 1:] ** 2 - X[:, :-1]
        return (X[:, 0] - 1.0) ** 2 + np.einsum("ij,ij,j->i", d, d, self._i)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        wd = self._i * (2.0 * X[:, 1:] ** 2 - X[:, :-1])  # i * d_i
        G = np.zeros_like(X)
        G[:, 0] = 2.0 * (X[:, 0] - 1.0)
        G[:, 1:] += 8.0 * wd * X[:, 1:]
        G[:, :-1] -= 2.0 * wd
        return G


class Rosenbrock(HedarProblem):
    r"""Rosenbrock function (Hedar ``rosen.m``), any n >= 2, on :math:`[-5, 10]^n`.

    .. math:: f(x) = \sum_{i=1}^{n-1}\big[100(x_i^2 - x_{i+1})^2 + (x_i - 1)^2\big]

    :math:`x^* = (1, \dots, 1)`, :math:`f^* = 0`.
    """

    hedar_id = "rosenbrock"
    family = "valley"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.ones(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        head = X[:, :-1]
        d = np.multiply(head, head)
        d -= X[:, 1:]  # in place: fresh temporaries of a large batch cost more than the arithmetic
        e = head - 1.0
        return 100.0 * np.einsum("ij,ij->i", d, d) + np.einsum("ij,ij->i", e, e)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        head = X[:, :-1]
        d = head * head - X[:, 1:]
        G = np.zeros_like(X)
        G[:, :-1] = 400.0 * head * d + 2.0 * (head - 1.0)
        G[:, 1:] -= 200.0 * d
        return G
