"""Hedar functions with steep ridges or drops: Easom and Michalewicz.

Both are smooth; their gradients exist everywhere (Easom's underflows to exactly 0 far from
the minimiser, which is the true value to double precision). Michalewicz takes its sines from
:mod:`._trig` (one SIMD tangent instead of the slow scalar float64 ``np.sin``, in place).
"""

from __future__ import annotations

import numpy as np

from . import _trig as trig
from ._base import HedarProblem, ipow_

PI = np.pi


class Easom(HedarProblem):
    r"""Easom function (Hedar ``easom.m``), n = 2, on :math:`[-100, 100]^2`.

    .. math:: f(x) = -\cos x_1 \cos x_2 \exp\big(-(x_1 - \pi)^2 - (x_2 - \pi)^2\big)

    :math:`x^* = (\pi, \pi)`, :math:`f^* = -1`. Gradient:
    :math:`\partial f/\partial x_1 = E\cos x_2\,[\sin x_1 + 2(x_1 - \pi)\cos x_1]` with
    :math:`E` the exponential (and symmetrically for :math:`x_2`).
    """

    hedar_id = "easom"
    family = "steep"

    @staticmethod
    def _exp(X: np.ndarray) -> np.ndarray:
        D = X - PI
        return np.exp(-np.einsum("ij,ij->i", D, D))

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return -np.cos(X[:, 0]) * np.cos(X[:, 1]) * self._exp(X)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        C, S = np.cos(X), np.sin(X)
        inner = S + 2.0 * (X - PI) * C  # d/dx_i of -cos(x_i) e^{-(x_i - pi)^2}, up to the sign
        return self._exp(X)[:, None] * inner * C[:, ::-1]


class Michalewicz(HedarProblem):
    r"""Michalewicz function (Hedar ``mich.m``), any n >= 1, on :math:`[0, \pi]^n`.

    .. math:: f(x) = -\sum_{i=1}^n \sin(x_i)\,\sin^{2m}\!\big(i\,x_i^2/\pi\big), \qquad m = 10

    The exact optimum is stored for Hedar's tabulated n = 2, 5, 10
    (:math:`f^* = -1.8013034100985532, -4.687658179088146, -9.66015171564134`); for other n,
    ``f_star`` and ``x_star`` are None (the function is separable, but no tabulated value is
    claimed). The tabulated values hold for m = 10 only.

    Gradient, with :math:`u_i = i x_i^2/\pi` and :math:`s_i = \sin u_i`:
    :math:`\partial f/\partial x_i = -\cos(x_i)\,s_i^{2m} - \sin(x_i)\,2m\,s_i^{2m-1}\cos(u_i)\,2 i x_i/\pi`.
    """

    hedar_id = "michalewicz"
    family = "steep"

    def _setup(self) -> None:
        self._m = int(self.constants["m"])
        self._i = np.arange(1.0, self.n + 1)

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        U = np.multiply(X, X)
        U *= self._i / PI
        P = ipow_(trig.sin_squared_(U), self._m)  # sin^{2m}(u), in U's memory
        return -np.einsum("ij,ij->i", trig.sin_(X.copy()), P)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        s, c = trig.sin_cos_(self._i * (X * X) / PI)
        sx, cx = trig.sin_cos_(X.copy())
        s_odd = s * ipow_(s * s, self._m - 1)  # s^(2m-1), exact at s = 0
        du = 2.0 * self._i * X / PI
        return -(cx * s_odd * s + sx * (2 * self._m) * s_odd * c * du)
