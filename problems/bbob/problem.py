"""One BBOB function (function id, dimension, instance) evaluated by COCO's own ``cocoex``.

The numbers are COCO's: :class:`cocoex.BareProblem` evaluates every point (a batch ``(k, n)``
in one call, which cocoex loops over in compiled code) and gives the instance's optimum
(``best_parameter``, ``best_value``). This module adds only the optframe ``Problem`` around it:
the bounds ``[-5, 5]^n`` of the BBOB suite, the name, and checks that turn bad input into a
one-line error before it reaches COCO's C code (which ends the whole process on an unknown
function id).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optframe.errors import ParameterError
from optframe.extras import require
from optframe.problem import Problem

#: COCO's short names of the 24 noiseless functions (the names in COCO's C sources, so
#: ``bbob:rastrigin`` is f3, the separable Rastrigin, and the rotated one is ``rastrigin_rotated``).
NAMES: dict[int, str] = {
    1: "sphere",
    2: "ellipsoid",
    3: "rastrigin",
    4: "bueche_rastrigin",
    5: "linear_slope",
    6: "attractive_sector",
    7: "step_ellipsoid",
    8: "rosenbrock",
    9: "rosenbrock_rotated",
    10: "ellipsoid_rotated",
    11: "discus",
    12: "bent_cigar",
    13: "sharp_ridge",
    14: "different_powers",
    15: "rastrigin_rotated",
    16: "weierstrass",
    17: "schaffers",
    18: "schaffers_ill_conditioned",
    19: "griewank_rosenbrock",
    20: "schwefel",
    21: "gallagher_101_peaks",
    22: "gallagher_21_peaks",
    23: "katsuura",
    24: "lunacek_bi_rastrigin",
}

#: COCO's five function groups (Hansen et al., "Real-parameter black-box optimization
#: benchmarking: noiseless functions definitions"), function id -> group.
GROUPS: dict[str, range] = {
    "separable": range(1, 6),
    "moderate": range(6, 10),
    "ill-conditioned": range(10, 15),
    "multimodal": range(15, 20),
    "weakly-structured": range(20, 25),
}

BOUND = 5.0  # every BBOB function is searched in [-5, 5]^n (its optimum lies in [-4, 4]^n)
PIP = "bbob"  # the optframe extra that installs cocoex


def group_of(function: int) -> str:
    """COCO's group of function ``function`` (1-24)."""
    return next(name for name, ids in GROUPS.items() if function in ids)


def _integer(value: Any, what: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"bbob: {what} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        span = f"{low}-{high}" if high is not None else f">= {low}"
        raise ParameterError(f"bbob: {what} = {value!r} is outside {span}")
    return int(value)


class BBOBProblem(Problem):
    """BBOB function ``function`` (1-24) of COCO's noiseless suite, instance ``instance``, in ``n`` dimensions.

    Parameters
    ----------
    function : int
        COCO's function id, 1-24 (:data:`NAMES`).
    n : int
        Dimension, at least 2 (COCO's suite publishes 2, 3, 5, 10, 20, 40; cocopp's tables and
        archived data use those).
    instance : int
        COCO's instance number, at least 1 (each instance shifts, rotates and offsets the function).
    """

    def __init__(self, function: int, n: int = 5, instance: int = 1):
        function = _integer(function, "function id", 1, 24)
        n = _integer(n, "n (the dimension)", 2)
        instance = _integer(instance, "instance", 1)
        cocoex = require("cocoex", PIP, f"bbob:f{function}")
        self._coco = cocoex.BareProblem("bbob", function, n, instance)
        self.function, self.instance = function, instance
        self.group = group_of(function)
        super().__init__(
            -BOUND,
            BOUND,
            n=n,
            name=f"bbob:f{function}(n={n}, instance={instance})",
            f_star=float(self._coco.best_value()),
            x_star=np.asarray(self._coco.best_parameter(), dtype=float),
        )

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        values: np.ndarray = np.asarray(self._coco(np.ascontiguousarray(X, dtype=float)), dtype=float).reshape(len(X))
        return values

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "suite": "bbob",
            "function": self.function,
            "instance": self.instance,
            "coco_name": NAMES[self.function],
            "group": self.group,
        }

    def __reduce__(self) -> tuple[Any, ...]:  # cocoex's object does not pickle: rebuild from the triple
        return BBOBProblem, (self.function, self.n, self.instance)
