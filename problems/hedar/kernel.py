"""Hedar functions built as sums of bumps around fixed centres: Hartmann H3,4 and H6,4
(Gaussian bumps) and Shekel S4,5, S4,7 and S4,10 (inverse quadratic bumps).

All are smooth (Shekel's denominators are at least c_i > 0), so every gradient exists
everywhere. The constants are Hedar's (``hart3.m``, ``hart6.m``, ``shekel.m``) and are read
from the data file.
"""

from __future__ import annotations

import numpy as np

from ._base import HedarProblem


class _Hartmann(HedarProblem):
    r"""Hartmann family: :math:`f(x) = -\sum_{i=1}^4 \alpha_i \exp\big(-\sum_j A_{ij}(x_j - P_{ij})^2\big)`.

    Gradient: :math:`\partial f/\partial x_j = \sum_i 2\alpha_i E_i A_{ij}(x_j - P_{ij})`.
    """

    family = "kernel"

    def _bumps(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``alpha_i E_i`` (k, 4) and the offsets ``x - P_i`` (k, 4, n)."""
        k = self.constants
        D = X[:, None, :] - k["P"]
        return k["alpha"] * np.exp(-np.einsum("ij,kij->ki", k["A"], D * D)), D

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return -self._bumps(X)[0].sum(axis=1)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        W, D = self._bumps(X)
        return 2.0 * np.einsum("ki,ij,kij->kj", W, self.constants["A"], D)


class Hartmann3(_Hartmann):
    r"""Hartmann function H3,4 (Hedar ``hart3.m``), n = 3, on :math:`[0, 1]^3`.

    .. math:: f(x) = -\sum_{i=1}^4 \alpha_i \exp\Big(-\sum_{j=1}^3 A_{ij}(x_j - P_{ij})^2\Big)

    with Hedar's constants, including :math:`P_{41} = 0.03815` (other sources use 0.0381):
    :math:`f^* = -3.862782147820755` at :math:`x^* = (0.114614, 0.555649, 0.852547)`.
    """

    hedar_id = "hartmann3"


class Hartmann6(_Hartmann):
    r"""Hartmann function H6,4 (Hedar ``hart6.m``), n = 6, on :math:`[0, 1]^6`.

    .. math:: f(x) = -\sum_{i=1}^4 \alpha_i \exp\Big(-\sum_{j=1}^6 A_{ij}(x_j - P_{ij})^2\Big)

    :math:`f^* = -3.322368011415515` at
    :math:`x^* = (0.201690, 0.150011, 0.476874, 0.275332, 0.311652, 0.657301)`.
    """

    hedar_id = "hartmann6"


class _Shekel(HedarProblem):
    r"""Shekel family: :math:`f(x) = -\sum_{i=1}^m \big[\sum_{j=1}^4 (x_j - A_{ij})^2 + c_i\big]^{-1}`.

    Gradient: :math:`\partial f/\partial x_j = \sum_i 2(x_j - A_{ij})/d_i^2` with :math:`d_i`
    the bracket.
    """

    family = "kernel"

    def _denominators(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``d_i`` (k, m) and the offsets ``x - A_i`` (k, m, 4)."""
        D = X[:, None, :] - self.constants["A"]
        return np.einsum("kij,kij->ki", D, D) + self.constants["c"], D

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return -(1.0 / self._denominators(X)[0]).sum(axis=1)

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        d, D = self._denominators(X)
        return 2.0 * np.einsum("ki,kij->kj", 1.0 / (d * d), D)


class Shekel5(_Shekel):
    r"""Shekel function S4,5 (Hedar ``shekel.m``, m = 5), n = 4, on :math:`[0, 10]^4`.

    .. math:: f(x) = -\sum_{i=1}^{5}\Big[\sum_{j=1}^4 (x_j - A_{ij})^2 + c_i\Big]^{-1}

    :math:`f^* = -10.153199679058227` at :math:`x^* \approx (4.0000372, 4.0001333, 4.0000372,
    4.0001333)`; Hedar's printed (4, 4, 4, 4) is rounded (f there is -10.1531958509790).
    """

    hedar_id = "shekel5"


class Shekel7(_Shekel):
    r"""Shekel function S4,7 (Hedar ``shekel.m``, m = 7), n = 4, on :math:`[0, 10]^4`.

    .. math:: f(x) = -\sum_{i=1}^{7}\Big[\sum_{j=1}^4 (x_j - A_{ij})^2 + c_i\Big]^{-1}

    :math:`f^* = -10.40294056681866` at :math:`x^* \approx (4.0005729, 4.0006894, 3.9994897,
    3.9996062)`.
    """

    hedar_id = "shekel7"


class Shekel10(_Shekel):
    r"""Shekel function S4,10 (Hedar ``shekel.m``, m = 10), n = 4, on :math:`[0, 10]^4`.

    .. math:: f(x) = -\sum_{i=1}^{10}\Big[\sum_{j=1}^4 (x_j - A_{ij})^2 + c_i\Big]^{-1}

    :math:`f^* = -10.536409816692043` at :math:`x^* \approx (4.0007465, 4.0005929, 3.9996634,
    3.9995098)`.
    """

    hedar_id = "shekel10"
