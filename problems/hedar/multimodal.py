"""Hedar functions with many local minima: Ackley, Branin, Griewank, Levy, Rastrigin,
Schwefel and Shubert.

Ackley is the one function of the suite whose gradient does not exist at a point of the
domain (x = 0); Schwefel's gradient exists everywhere but is not Lipschitz at x_i = 0.
The n-dimensional ones take sines and cosines from :mod:`._trig` (one SIMD tangent instead of
the slow scalar float64 ``np.sin``/``np.cos``, computed in place in fresh arrays); Branin and
Shubert (n = 2) use numpy's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _trig as trig
from ._base import HedarProblem, facts, row_sum

PI = np.pi


class Ackley(HedarProblem):
    r"""Ackley function (Hedar ``ackley.m``), any n >= 1, on :math:`[-15, 30]^n`.

    .. math::
        f(x) = -a\exp\Big(-b\sqrt{\tfrac1n\textstyle\sum_i x_i^2}\Big)
               - \exp\Big(\tfrac1n\textstyle\sum_i\cos(c x_i)\Big) + a + e,
        \qquad a = 20,\ b = 0.2,\ c = 2\pi

    evaluated as :math:`a(1 - e^{-br}) + (e - e^{\bar c})` with :math:`r = \sqrt{\sum_i x_i^2/n}`
    and :math:`\bar c = \sum_i \cos(c x_i)/n`: the same function, exactly 0 at
    :math:`x^* = 0` (:math:`f^* = 0`).

    Gradient:
    :math:`\partial f/\partial x_i = a b\,e^{-br} x_i/(n r) + (c/n)\,e^{\bar c}\sin(c x_i)`.
    It does **not exist at x = 0** (the first term is a cone there); ``gradient`` returns 0
    at that point, which is a subgradient (0 lies in the subdifferential at the minimiser).
    """

    hedar_id = "ackley"
    family = "multimodal"
    smooth = False
    gradient_note = "not differentiable at x = 0 (a cone); gradient() returns the subgradient 0 there"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        a, b, c = self.constants["a"], self.constants["b"], self.constants["c"]
        r = np.sqrt(np.einsum("ij,ij->i", X, X) / self.n)
        ecos = np.exp(row_sum(trig.cos_(c * X)) / self.n)
        return -a * np.expm1(-b * r) + (math.e - ecos)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        a, b, c = self.constants["a"], self.constants["b"], self.constants["c"]
        r = np.sqrt(np.einsum("ij,ij->i", X, X) / self.n)
        S, C = trig.sin_cos_(c * X)
        safe = np.where(r > 0.0, r, 1.0)
        radial = np.where(r > 0.0, a * b * np.exp(-b * r) / (self.n * safe), 0.0)
        return radial[:, None] * X + (c / self.n * np.exp(row_sum(C) / self.n))[:, None] * S


class Branin(HedarProblem):
    r"""Branin RCOS function (Hedar ``branin.m``), n = 2, on :math:`[-5, 10] \times [0, 15]`.

    .. math::
        f(x) = a(x_2 - b x_1^2 + c x_1 - r)^2 + s(1 - t)\cos x_1 + s,
        \quad a = 1,\ b = \tfrac{5.1}{4\pi^2},\ c = \tfrac5\pi,\ r = 6,\ s = 10,\ t = \tfrac1{8\pi}

    Three global minimisers :math:`(-\pi, 12.275), (\pi, 2.275), (3\pi, 2.475)`,
    :math:`f^* = 5/(4\pi) = 0.3978873577297384`.
    """

    hedar_id = "branin"
    family = "multimodal"

    def _inner(self, X: np.ndarray) -> np.ndarray:
        k = self.constants
        x1 = X[:, 0]
        return X[:, 1] - k["b"] * x1 * x1 + k["c"] * x1 - k["r"]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        k = self.constants
        q = self._inner(X)
        return k["a"] * q * q + k["s"] * (1.0 - k["t"]) * np.cos(X[:, 0]) + k["s"]

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        k = self.constants
        q2 = 2.0 * k["a"] * self._inner(X)
        g1 = q2 * (k["c"] - 2.0 * k["b"] * X[:, 0]) - k["s"] * (1.0 - k["t"]) * np.sin(X[:, 0])
        return np.column_stack([g1, q2])


class Griewank(HedarProblem):
    r"""Griewank function (Hedar ``griewank.m``), any n >= 1, on :math:`[-600, 600]^n`.

    .. math:: f(x) = \tfrac{1}{4000}\sum_{i=1}^n x_i^2 - \prod_{i=1}^n\cos(x_i/\sqrt i) + 1

    :math:`x^* = 0`, :math:`f^* = 0`. Gradient:
    :math:`x_j/2000 + \sin(x_j/\sqrt j)/\sqrt j\,\prod_{i\ne j}\cos(x_i/\sqrt i)`, with the
    products over :math:`i \ne j` formed from prefix and suffix products (no division, so
    exact where a cosine vanishes).
    """

    hedar_id = "griewank"
    family = "multimodal"

    def _setup(self) -> None:
        self._root = np.sqrt(np.arange(1.0, self.n + 1))

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        fr = self.constants["fr"]
        return np.einsum("ij,ij->i", X, X) / fr + (1.0 - trig.cos_(X / self._root).prod(axis=1))

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        fr = self.constants["fr"]
        S, C = trig.sin_cos_(X / self._root)
        ones = np.ones((X.shape[0], 1))
        before = np.cumprod(np.hstack([ones, C[:, :-1]]), axis=1)  # prod of C[:, :j]
        after = np.cumprod(np.hstack([ones, C[:, :0:-1]]), axis=1)[:, ::-1]  # prod of C[:, j+1:]
        return 2.0 * X / fr + S / self._root * before * after


class Levy(HedarProblem):
    r"""Levy function (Hedar ``levy.m``), any n >= 2, on :math:`[-10, 10]^n`.

    With :math:`z_i = 1 + (x_i - 1)/4`,

    .. math::
        f(x) = \sin^2(\pi z_1) + \sum_{i=1}^{n-1}(z_i - 1)^2\big[1 + 10\sin^2(\pi z_i + 1)\big]
               + (z_n - 1)^2\big[1 + \sin^2(2\pi z_n)\big]

    (Hedar's form: :math:`\sin^2(\pi z_i + 1)` inside the sum, not the "Levy 3" form with
    :math:`z_{i+1}`). :math:`x^* = (1, \dots, 1)`, :math:`f^* = 0`.
    """

    hedar_id = "levy"
    family = "multimodal"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.ones(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        # Two (k, n) arrays, updated in place: Z (then (z - 1)^2) and the bracket B.
        Z = np.subtract(X, 1.0)
        Z *= 0.25
        Z += 1.0
        first = trig.sin_squared_(PI * Z[:, 0])
        last = (Z[:, -1] - 1.0) ** 2 * (1.0 + trig.sin_squared_(2 * PI * Z[:, -1]))
        B = np.multiply(Z[:, :-1], PI)
        B += 1.0
        trig.sin_squared_(B)
        B *= 10.0
        B += 1.0
        Z -= 1.0
        Z *= Z
        return first + np.einsum("ij,ij->i", Z[:, :-1], B) + last

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        Z = 1.0 + (X - 1.0) / 4.0
        w, u = Z[:, :-1] - 1.0, PI * Z[:, :-1] + 1.0
        wn, zn = Z[:, -1] - 1.0, Z[:, -1]
        S, C = trig.sin_cos_(u)
        Sn, Cn = trig.sin_cos_(2 * PI * zn)
        GZ = np.zeros_like(X)
        GZ[:, :-1] = 2.0 * w * (1.0 + 10.0 * S * S) + 20.0 * PI * w * w * S * C  # sin 2u = 2 S C
        GZ[:, -1] = 2.0 * wn * (1.0 + Sn * Sn) + 4 * PI * wn * wn * Sn * Cn
        GZ[:, 0] += PI * trig.sin_(2 * PI * Z[:, 0])
        return GZ / 4.0  # dz/dx = 1/4


class Rastrigin(HedarProblem):
    r"""Rastrigin function (Hedar ``rast.m``), any n >= 1, on :math:`[-5.12, 5.12]^n`.

    .. math:: f(x) = 10n + \sum_{i=1}^n\big(x_i^2 - 10\cos(2\pi x_i)\big)

    evaluated as :math:`\sum_i \big(x_i^2 + 10(1 - \cos 2\pi x_i)\big)` (the same function,
    exactly 0 at :math:`x^* = 0`, :math:`f^* = 0`). Gradient :math:`2x_i + 20\pi\sin(2\pi x_i)`.
    """

    hedar_id = "rastrigin"
    family = "multimodal"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        return 0.0, [np.zeros(n)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        # 10 (1 - cos 2 pi x) = 20 sin^2(pi x), exactly 0 at x = 0
        return np.einsum("ij,ij->i", X, X) + 20.0 * row_sum(trig.sin_squared_(PI * X))

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        G = trig.sin_(2 * PI * X)
        G *= 20.0 * PI
        G += 2.0 * X
        return G


class Schwefel(HedarProblem):
    r"""Schwefel function (Hedar ``schw.m``), any n >= 1, on :math:`[-500, 500]^n`.

    .. math:: f(x) = 418.9829\,n - \sum_{i=1}^n x_i \sin\big(\sqrt{|x_i|}\big)

    Hedar's offset 418.9829 is rounded: :math:`\max_x x\sin\sqrt{x} = 418.98288727243374`, so
    the exact minimum is :math:`f^* = n\,(418.9829 - 418.98288727243374) \approx
    1.2728\times10^{-5}\,n`, not 0, at :math:`x^*_i = 420.9687463599821`.

    Gradient: :math:`\partial f/\partial x_i = -\big(\sin s_i + \tfrac{s_i}{2}\cos s_i\big)`,
    :math:`s_i = \sqrt{|x_i|}`. It exists everywhere, including :math:`x_i = 0` (where it is
    0), but it is not Lipschitz there: the second derivative grows like
    :math:`|x_i|^{-1/2}`, so finite differences across :math:`x_i = 0` are inaccurate.
    """

    hedar_id = "schwefel"
    family = "multimodal"
    smooth = False
    gradient_note = "gradient exists everywhere but is not Lipschitz at x_i = 0 (Hessian ~ |x_i|^-1/2)"

    def closed_form_optimum(self, n: int) -> tuple[float, Any]:
        k = self.constants
        x1 = facts(self.hedar_id)["optima"][0]["x_star"][0][0]  # separable: the 1-D minimiser
        return float(n * (k["offset_per_dim"] - k["offset_per_dim_exact"])), [np.full(n, x1)]

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        offset = self.constants["offset_per_dim"] * self.n
        root = np.abs(X)
        np.sqrt(root, out=root)
        return offset - np.einsum("ij,ij->i", X, trig.sin_(root))

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        s = np.sqrt(np.abs(X))
        S, C = trig.sin_cos_(s.copy())
        return -(S + 0.5 * s * C)


class Shubert(HedarProblem):
    r"""Shubert function (Hedar ``shub.m``), n = 2, on :math:`[-10, 10]^2`.

    .. math::
        f(x) = \Big(\sum_{i=1}^5 i\cos\big((i+1)x_1 + i\big)\Big)
               \Big(\sum_{i=1}^5 i\cos\big((i+1)x_2 + i\big)\Big)

    18 global minimisers, :math:`f^* = -186.7309088310239`.
    """

    hedar_id = "shubert"
    family = "multimodal"
    _I = np.arange(1.0, 6.0)

    def _phases(self, X: np.ndarray) -> np.ndarray:
        return (self._I + 1.0) * X[:, :, None] + self._I  # (k, 2, 5)

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        S = np.einsum("ijk,k->ij", np.cos(self._phases(X)), self._I)
        return S[:, 0] * S[:, 1]

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        phase = self._phases(X)
        S = np.einsum("ijk,k->ij", np.cos(phase), self._I)
        dS = -np.einsum("ijk,k->ij", np.sin(phase), self._I * (self._I + 1.0))
        return dS * S[:, ::-1]
