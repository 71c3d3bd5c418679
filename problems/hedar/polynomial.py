r"""Polynomial Hedar functions of no single shape class: Beale, Colville, Goldstein & Price,
Perm :math:`P_{n,\beta}` and Powell.

All are polynomials, so every gradient exists everywhere.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from ._base import BracketSumProblem, HedarProblem


class Beale(HedarProblem):
    r"""Beale function (Hedar ``beale.m``), n = 2, on :math:`[-4.5, 4.5]^2`.

    .. math:: f(x) = \sum_{k=1}^3 r_k^2, \quad r_k = c_k - x_1 + x_1 x_2^k, \quad
              c = (1.5, 2.25, 2.625)

    :math:`x^* = (3, 0.5)`, :math:`f^* = 0`. Gradient:
    :math:`(2\sum_k r_k(x_2^k - 1),\ 2\sum_k r_k\,k\,x_1 x_2^{k-1})`.
    """

    hedar_id = "beale"
    family = "polynomial"
    _C = (1.5, 2.25, 2.625)

    def _terms(self, X: np.ndarray) -> Iterator[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
        """Yield ``(k, x2^(k-1), x2^k, r_k)`` for k = 1, 2, 3."""
        x1, x2 = X[:, 0], X[:, 1]
        power = np.ones_like(x2)
        for k, c in enumerate(self._C, start=1):
            previous, power = power, power * x2
            yield k, previous, power, c - x1 + x1 * power

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        total = np.zeros(len(X))  # 0 + r1^2 + r2^2 + r3^2, the same additions as sum() made
        for *_, r in self._terms(X):
            total = total + r * r
        return total

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        G = np.zeros_like(X)
        for k, previous, power, r in self._terms(X):
            G[:, 0] += 2.0 * r * (power - 1.0)
            G[:, 1] += 2.0 * k * r * X[:, 0] * previous
        return G


class Colville(HedarProblem):
    r"""Colville function (Hedar ``colville.m``), n = 4, on :math:`[-10, 10]^4`.

    .. math::
        f(x) = 100(x_1^2 - x_2)^2 + (x_1 - 1)^2 + (x_3 - 1)^2 + 90(x_3^2 - x_4)^2
               + 10.1\big((x_2 - 1)^2 + (x_4 - 1)^2\big) + 19.8(x_2 - 1)(x_4 - 1)

    :math:`x^* = (1, 1, 1, 1)`, :math:`f^* = 0`.
    """

    hedar_id = "colville"
    family = "polynomial"

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        x1, x2, x3, x4 = X.T
        a, b = x1 * x1 - x2, x3 * x3 - x4
        return (
            100.0 * a * a
            + (x1 - 1.0) ** 2
            + (x3 - 1.0) ** 2
            + 90.0 * b * b
            + 10.1 * ((x2 - 1.0) ** 2 + (x4 - 1.0) ** 2)
            + 19.8 * (x2 - 1.0) * (x4 - 1.0)
        )

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        x1, x2, x3, x4 = X.T
        a, b = x1 * x1 - x2, x3 * x3 - x4
        return np.column_stack(
            [
                400.0 * x1 * a + 2.0 * (x1 - 1.0),
                -200.0 * a + 20.2 * (x2 - 1.0) + 19.8 * (x4 - 1.0),
                2.0 * (x3 - 1.0) + 360.0 * x3 * b,
                -180.0 * b + 20.2 * (x4 - 1.0) + 19.8 * (x2 - 1.0),
            ]
        )


class GoldsteinPrice(HedarProblem):
    r"""Goldstein & Price function (Hedar ``gold.m``), n = 2, on :math:`[-2, 2]^2`.

    .. math::
        f(x) = \big[1 + (x_1 + x_2 + 1)^2 P\big]\big[30 + (2x_1 - 3x_2)^2 Q\big],\\
        P = 19 - 14x_1 + 3x_1^2 - 14x_2 + 6x_1x_2 + 3x_2^2,\\
        Q = 18 - 32x_1 + 12x_1^2 + 48x_2 - 36x_1x_2 + 27x_2^2

    :math:`x^* = (0, -1)`, :math:`f^* = 3` (the "-3" in ``gold.m``'s header is a typo).
    """

    hedar_id = "goldstein_price"
    family = "polynomial"

    @staticmethod
    def _factors(X: np.ndarray) -> tuple[np.ndarray, ...]:
        """``A``, ``B`` and their partial derivatives ``A1, A2, B1, B2``."""
        x1, x2 = X[:, 0], X[:, 1]
        u, v = x1 + x2 + 1.0, 2.0 * x1 - 3.0 * x2
        P = 19.0 - 14.0 * x1 + 3.0 * x1 * x1 - 14.0 * x2 + 6.0 * x1 * x2 + 3.0 * x2 * x2
        Q = 18.0 - 32.0 * x1 + 12.0 * x1 * x1 + 48.0 * x2 - 36.0 * x1 * x2 + 27.0 * x2 * x2
        dP = -14.0 + 6.0 * x1 + 6.0 * x2  # dP/dx1 = dP/dx2
        A1 = A2 = 2.0 * u * P + u * u * dP
        B1 = 4.0 * v * Q + v * v * (-32.0 + 24.0 * x1 - 36.0 * x2)
        B2 = -6.0 * v * Q + v * v * (48.0 - 36.0 * x1 + 54.0 * x2)
        return 1.0 + u * u * P, 30.0 + v * v * Q, A1, A2, B1, B2

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        A, B, *_ = self._factors(X)
        return A * B

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        A, B, A1, A2, B1, B2 = self._factors(X)
        return np.column_stack([A1 * B + A * B1, A2 * B + A * B2])


class Perm(BracketSumProblem):
    r"""Perm function :math:`P_{n,\beta}` (Hedar ``perm.m``), any n >= 1, on :math:`[-n, n]^n`.

    .. math::
        f(x) = \sum_{k=1}^n\Big[\sum_{j=1}^n (j^k + \beta)\big((x_j/j)^k - 1\big)\Big]^2,
        \qquad \beta = 0.5

    :math:`x^* = (1, 2, \dots, n)`, :math:`f^* = 0`. Hedar's MATLAB default n = 4 is the
    registry default. Gradient: :math:`\sum_k 2 s_k (j^k + \beta)\,k\,(x_j/j)^{k-1}/j` with
    :math:`s_k` the bracket. The coefficients :math:`j^k` grow like :math:`n^n`: values lose
    relative accuracy to cancellation for n beyond about 10 and overflow past n of about 140.
    """

    hedar_id = "perm"
    family = "polynomial"

    def _setup(self) -> None:
        j = np.arange(1.0, self.n + 1)
        self._j = j
        self._coef = j[None, :] ** np.arange(1.0, self.n + 1)[:, None] + self.constants["beta"]  # (k, j)

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.arange(1.0, n + 1)]

    def _brackets(self, X: np.ndarray) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """Yield ``(k, (x/j)^(k-1), s_k)`` for k = 1..n (loop over the dimension, not the points)."""
        Y = X / self._j
        power = np.ones_like(X)
        for k in range(1, self.n + 1):
            previous, power = power, power * Y
            yield k, previous, np.einsum("ij,j->i", power - 1.0, self._coef[k - 1])

    def _slope(self, k: int, previous: np.ndarray) -> np.ndarray:
        return self._coef[k - 1] / self._j * previous


class Powell(HedarProblem):
    r"""Powell's singular function (Hedar ``powell.m``), n a multiple of 4, on :math:`[-4, 5]^n`.

    .. math::
        f(x) = \sum_{i=1}^{n/4}\big[(x_{4i-3} + 10x_{4i-2})^2 + 5(x_{4i-1} - x_{4i})^2
               + (x_{4i-2} - 2x_{4i-1})^4 + 10(x_{4i-3} - x_{4i})^4\big]

    :math:`x^* = 0`, :math:`f^* = 0` (Hedar's page prints (3, -1, 0, 1, ...), the classical
    start point, where f = 215 per block). Hedar's MATLAB default n = 24 is the registry default.
    """

    hedar_id = "powell"
    family = "polynomial"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _blocks(self, X: np.ndarray) -> tuple[np.ndarray, ...]:
        B = X.reshape(X.shape[0], self.n // 4, 4)
        a, b, c, d = B[..., 0], B[..., 1], B[..., 2], B[..., 3]
        return a + 10.0 * b, c - d, b - 2.0 * c, a - d

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        p, q, r, s = self._blocks(X)
        r2, s2 = r * r, s * s
        return (p * p + 5.0 * q * q + r2 * r2 + 10.0 * s2 * s2).sum(axis=1)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        p, q, r, s = self._blocks(X)
        r3, s3 = 4.0 * r**3, 40.0 * s**3
        G = np.stack([2.0 * p + s3, 20.0 * p + r3, 10.0 * q - 2.0 * r3, -10.0 * q - s3], axis=-1)
        return G.reshape(X.shape)
