"""Bowl-shaped Hedar functions: Bohachevsky 1-3, Perm0, Sphere, Sum Squares and Trid.

All are smooth; every gradient below is analytic and exists everywhere.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from ._base import BracketSumProblem, HedarProblem

PI = np.pi


class Bohachevsky1(HedarProblem):
    r"""Bohachevsky function 1 (Hedar ``boh1.m``), n = 2, on :math:`[-100, 100]^2`.

    .. math:: f(x) = x_1^2 + 2x_2^2 - 0.3\cos(3\pi x_1) - 0.4\cos(4\pi x_2) + 0.7

    evaluated as :math:`x_1^2 + 2x_2^2 + 0.3(1-\cos 3\pi x_1) + 0.4(1-\cos 4\pi x_2)`, which
    is the same function and exactly 0 at the minimiser :math:`x^* = (0, 0)`, :math:`f^* = 0`.
    """

    hedar_id = "bohachevsky1"
    family = "bowl"

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        return x1**2 + 2 * x2**2 + 0.3 * (1 - np.cos(3 * PI * x1)) + 0.4 * (1 - np.cos(4 * PI * x2))

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        g1 = 2 * x1 + 0.9 * PI * np.sin(3 * PI * x1)
        g2 = 4 * x2 + 1.6 * PI * np.sin(4 * PI * x2)
        return np.column_stack([g1, g2])


class Bohachevsky2(HedarProblem):
    r"""Bohachevsky function 2 (Hedar ``boh2.m``), n = 2, on :math:`[-100, 100]^2`.

    .. math:: f(x) = x_1^2 + 2x_2^2 - 0.3\cos(3\pi x_1)\cos(4\pi x_2) + 0.3

    :math:`x^* = (0, 0)`, :math:`f^* = 0`.
    """

    hedar_id = "bohachevsky2"
    family = "bowl"

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        return x1**2 + 2 * x2**2 + 0.3 * (1 - np.cos(3 * PI * x1) * np.cos(4 * PI * x2))

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        a, b = 3 * PI * x1, 4 * PI * x2
        g1 = 2 * x1 + 0.9 * PI * np.sin(a) * np.cos(b)
        g2 = 4 * x2 + 1.2 * PI * np.cos(a) * np.sin(b)
        return np.column_stack([g1, g2])


class Bohachevsky3(HedarProblem):
    r"""Bohachevsky function 3 (Hedar ``boh3.m``), n = 2, on :math:`[-100, 100]^2`.

    .. math:: f(x) = x_1^2 + 2x_2^2 - 0.3\cos(3\pi x_1 + 4\pi x_2) + 0.3

    :math:`x^* = (0, 0)`, :math:`f^* = 0`.
    """

    hedar_id = "bohachevsky3"
    family = "bowl"

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        return x1**2 + 2 * x2**2 + 0.3 * (1 - np.cos(3 * PI * x1 + 4 * PI * x2))

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        x1, x2 = X[:, 0], X[:, 1]
        s = 0.3 * np.sin(3 * PI * x1 + 4 * PI * x2)
        return np.column_stack([2 * x1 + 3 * PI * s, 4 * x2 + 4 * PI * s])


class Perm0(BracketSumProblem):
    r"""Perm function :math:`P^0_{n,\beta}` (Hedar's page 2545), any n >= 1, on :math:`[-n, n]^n`.

    .. math::
        f(x) = \sum_{k=1}^n \Big[\sum_{j=1}^n (j + \beta)\big(x_j^k - j^{-k}\big)\Big]^2,
        \qquad \beta = 10

    :math:`x^* = (1, 1/2, \dots, 1/n)`, :math:`f^* = 0` for every n. Hedar's ``perm0.m`` was
    not found; :math:`\beta = 10` follows Surjanovic & Bingham's ``perm0db`` (any
    :math:`\beta > 0` keeps the same minimiser).

    Gradient: :math:`\partial f/\partial x_j = \sum_k 2 s_k (j+\beta)\,k\,x_j^{k-1}` with
    :math:`s_k` the bracket.
    """

    hedar_id = "perm0"
    family = "bowl"

    def _setup(self) -> None:
        self._j = np.arange(1.0, self.n + 1)
        self._w = self._j + self.constants["beta"]

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [1.0 / np.arange(1.0, n + 1)]

    def _brackets(self, X: np.ndarray) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """Yield ``(k, x^(k-1), s_k)`` for k = 1..n; a loop over the dimension, not the points."""
        power = np.ones_like(X)
        for k in range(1, self.n + 1):
            previous, power = power, power * X
            yield k, previous, np.einsum("ij,j->i", power - self._j ** (-k), self._w)

    def _slope(self, k: int, previous: np.ndarray) -> np.ndarray:
        return self._w * previous


class Sphere(HedarProblem):
    r"""Sphere function (Hedar ``sphere.m``), any n >= 1, on :math:`[-5.12, 5.12]^n`.

    .. math:: f(x) = \sum_{i=1}^n x_i^2

    :math:`x^* = 0`, :math:`f^* = 0`. Hedar's MATLAB default n = 30 is the registry default.
    """

    hedar_id = "sphere"
    family = "bowl"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", X, X)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        return 2.0 * X


class SumSquares(HedarProblem):
    r"""Sum Squares function (Hedar ``sum2.m``), any n >= 1, on :math:`[-10, 10]^n`.

    .. math:: f(x) = \sum_{i=1}^n i\,x_i^2

    :math:`x^* = 0`, :math:`f^* = 0`. Hedar's MATLAB default n = 20 is the registry default.
    """

    hedar_id = "sum_squares"
    family = "bowl"

    def _setup(self) -> None:
        self._i = np.arange(1.0, self.n + 1)

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij,j->i", X, X, self._i)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        return 2.0 * self._i * X


class Trid(HedarProblem):
    r"""Trid function (Hedar ``trid.m``), any n >= 2, on :math:`[-n^2, n^2]^n`.

    .. math:: f(x) = \sum_{i=1}^n (x_i - 1)^2 - \sum_{i=2}^n x_i x_{i-1}

    Closed form: :math:`x^*_i = i(n + 1 - i)`, :math:`f^* = -n(n+4)(n-1)/6`, so
    :math:`f^* = -50` for n = 6 and :math:`-210` for n = 10 (Hedar's page prints -200 for
    n = 10, which is wrong).
    """

    hedar_id = "trid"
    family = "bowl"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        i = np.arange(1.0, n + 1)
        return -n * (n + 4) * (n - 1) / 6.0, [i * (n + 1 - i)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        d = X - 1.0
        return np.einsum("ij,ij->i", d, d) - np.einsum("ij,ij->i", X[:, 1:], X[:, :-1])

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        G = 2.0 * (X - 1.0)
        G[:, 1:] -= X[:, :-1]
        G[:, :-1] -= X[:, 1:]
        return G
