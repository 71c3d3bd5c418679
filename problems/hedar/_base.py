"""Shared machinery of the Hedar problems: the facts file, dimension rules, names and metadata.

Every Hedar problem is a :class:`HedarProblem` subclass that names its ``hedar_id``; the
domain, the constants, the dimension rule and the exact optima come from the project's copy
of the facts, ``optframe/problems/data/hedar.json``, so no number is typed twice.
"""

from __future__ import annotations

import abc
import ast
import json
import math
import numbers
import operator
from collections.abc import Callable, Iterator
from functools import lru_cache
from importlib import resources
from typing import Any, ClassVar

import numpy as np

from optframe.errors import ParameterError
from optframe.problem import Problem

DATA_FILE = "data/hedar.json"

_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}


@lru_cache(maxsize=1)
def load_facts() -> dict[str, Any]:
    """The whole facts file (parsed once per process)."""
    text = resources.files("optframe.problems").joinpath(DATA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def facts(hedar_id: str) -> dict[str, Any]:
    """The facts of one function: title, dims, domain, constants, optima, paper_dims."""
    return load_facts()["functions"][hedar_id]


def expression(value: Any, n: int | None = None) -> float:
    """Value of a number or of a data-file expression such as ``'2*pi'`` or ``'-n^2'``.

    Only numbers, ``pi``, ``n``, unary minus and ``+ - * / ^`` are accepted (no ``eval``).
    """
    if isinstance(value, numbers.Real):
        return float(value)
    tree = ast.parse(str(value).replace("^", "**"), mode="eval")
    return _expression_node(tree.body, {"pi": math.pi, "n": n}, value)


def _expression_node(node: ast.AST, names: dict[str, float | None], text: Any) -> float:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.Name) and names.get(node.id) is not None:
        return float(names[node.id])  # type: ignore[arg-type]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_expression_node(node.operand, names, text)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left = _expression_node(node.left, names, text)
        return _BINARY[type(node.op)](left, _expression_node(node.right, names, text))
    raise ValueError(f"unsupported expression {text!r} in {DATA_FILE}")


def constant(value: Any) -> float | np.ndarray:
    """A constant from the data file: a float, or a read-only float array for lists."""
    if isinstance(value, list):
        arr = np.array(value, dtype=float)
        arr.setflags(write=False)
        return arr
    return expression(value)


def ipow_(a: np.ndarray, m: int) -> np.ndarray:
    """``a**m`` for an integer ``m >= 0``, overwriting and returning ``a`` (a fresh array).

    Square-and-multiply from the leading bit: exact integer powers by multiplication are
    several times faster than ``np.power`` (one ``pow`` call per element) and keep signs and
    zeros exact; working in place avoids fresh temporaries (one copy of ``a`` is kept when
    ``m`` is not a power of two).
    """
    if m == 0:
        a[...] = 1.0
        return a
    bits = bin(m)[3:]  # the bits after the leading 1
    base = a.copy() if "1" in bits else None
    for bit in bits:
        np.multiply(a, a, out=a)
        if bit == "1":
            a *= base
    return a


def row_sum(A: np.ndarray) -> np.ndarray:
    """Sum of each row of ``A`` (k, n).

    ``np.einsum`` is several times faster than ``A.sum(axis=1)`` over a short last axis.
    """
    return np.einsum("ij->i", A)


def resolve_dimension(hedar_id: str, dims: dict[str, Any], n: Any) -> int:
    """Check ``n`` against the function's dimension rule; ``None`` gives the default.

    Raises
    ------
    ParameterError
        (a ``ValueError``) naming the bad value and the valid ones.
    """
    if n is None:
        return default_dimension(dims)
    if isinstance(n, bool) or not isinstance(n, numbers.Integral):
        raise ParameterError(f"hedar:{hedar_id}: n must be an integer, got n = {n!r}")
    n = int(n)
    kind = dims["kind"]
    if kind == "fixed" and n != dims["n"]:
        raise ParameterError(f"hedar:{hedar_id} is defined only for n = {dims['n']}, got n = {n}")
    if kind == "any" and n < dims["min"]:
        raise ParameterError(f"hedar:{hedar_id} needs n >= {dims['min']}, got n = {n}")
    if kind == "multiple_of_4" and (n < 4 or n % 4):
        raise ParameterError(f"hedar:{hedar_id} needs n to be a multiple of 4 (4, 8, 12, ...), got n = {n}")
    return n


def default_dimension(dims: dict[str, Any]) -> int:
    """The fixed dimension, else Hedar's MATLAB default, else the largest customary one.

    (Only Perm0, whose ``perm0.m`` was not found, has no MATLAB default; its customary
    largest dimension 4 is also Perm's MATLAB default.)
    """
    if dims["kind"] == "fixed":
        return int(dims["n"])
    if dims.get("matlab_default") is not None:
        return int(dims["matlab_default"])
    return int(max(dims["customary"]))


def tabulated_optimum(info: dict[str, Any], n: int) -> dict[str, Any] | None:
    """The data file's optimum entry for dimension ``n`` (None when not listed)."""
    for entry in info["optima"]:
        if entry["n"] == n:
            return entry
    return None


class HedarProblem(Problem):
    """Base class of the Hedar test functions (not registered itself).

    Parameters
    ----------
    n : int, optional
        Dimension; checked against the function's rule (fixed, ``>= min`` or a multiple of 4).
        ``None`` gives the default (:func:`default_dimension`).

    Attributes
    ----------
    hedar_id : str
        Registry key, e.g. ``"michalewicz"``; the registry name is ``"hedar:" + hedar_id``.
    title, hedar_name, hedar_page, hedar_matlab : str or None
        Display name, Hedar's page title, page URL and MATLAB file name.
    family : str
        Shape class used to group the functions (module name): ``"bowl"``, ``"plate"``,
        ``"valley"``, ``"steep"``, ``"multimodal"``, ``"polynomial"`` or ``"kernel"``.
    variable_dimension : bool
        Whether the function is defined for more than one ``n``.
    dims_kind : str
        ``"fixed"``, ``"any"`` or ``"multiple_of_4"``.
    default_n, min_n : int
        Dimension used when ``n`` is not given; smallest valid dimension.
    tabulated_dims : tuple of int
        Dimensions whose exact optimum is stored in the data file.
    customary_dims : tuple of int
        Dimensions customarily used with this function (2, 5, 10 for most n-dimensional ones).
    paper_dims : tuple of int
        Dimensions at which Yin, Wang & Wei (2011) used the function (empty if not used).
    in_paper : bool
        Whether this instance (its ``n``) appears in the paper's Tables 2-3.
    f_star_hedar_page : str or None
        The optimum as printed on Hedar's page (rounded; ``[sic]`` marks a wrong one).
    optimum_source : str or None
        ``"tabulated"`` (data file), ``"closed form"`` or None (unknown for this ``n``).
    constants : dict
        The function's constants (floats and read-only arrays) as in Hedar's MATLAB code.
    smooth : bool
        Whether the gradient exists and is continuous everywhere in the domain;
        ``gradient_note`` says where it fails.
    spec : str
        Registry spec that rebuilds this problem (equal to ``name``).
    """

    hedar_id: ClassVar[str]
    family: ClassVar[str]
    smooth: ClassVar[bool] = True
    gradient_note: ClassVar[str] = "smooth everywhere"

    def __init__(self, n: int | None = None) -> None:
        info = facts(self.hedar_id)
        n = resolve_dimension(self.hedar_id, info["dims"], n)
        self.constants = {key: constant(value) for key, value in info["constants"].items()}
        lower = _bound(info["domain"]["lower"], n)
        upper = _bound(info["domain"]["upper"], n)
        f_star, x_star, source = self._optimum(info, n)
        variable = info["dims"]["kind"] != "fixed"
        name = f"hedar:{self.hedar_id}(n={n})" if variable else f"hedar:{self.hedar_id}"
        super().__init__(lower, upper, n=n, name=name, f_star=f_star, x_star=x_star)
        self._set_metadata(info, variable, source)
        self._setup()

    # ----------------------------------------------------------------- hooks
    def _setup(self) -> None:
        """Precompute dimension-dependent arrays (weights, coefficients); optional."""

    def closed_form_optimum(self, n: int) -> tuple[float | None, Any]:
        """``(f_star, x_star)`` in closed form for dimension ``n``; ``(None, None)`` if unknown.

        Fixed-dimension functions rely on the data file only; variable-dimension ones override
        this so that any valid ``n`` gets its optimum. Tests check it against the data file.
        """
        return None, None

    # ----------------------------------------------------------------- internals
    def _optimum(self, info: dict[str, Any], n: int) -> tuple[float | None, Any, str | None]:
        entry = tabulated_optimum(info, n)
        if entry is not None:
            return entry["f_star"], entry["x_star"], "tabulated"
        f_star, x_star = self.closed_form_optimum(n)
        return f_star, x_star, (None if f_star is None else "closed form")

    def _set_metadata(self, info: dict[str, Any], variable: bool, source: str | None) -> None:
        dims = info["dims"]
        entry = tabulated_optimum(info, self.n)
        self.title = info["title"]
        self.hedar_name = info["hedar_name"]
        self.hedar_page = info["hedar_page"]
        self.hedar_matlab = info["hedar_matlab"]
        self.variable_dimension = variable
        self.dims_kind = dims["kind"]
        self.default_n = default_dimension(dims)
        self.min_n = int(dims["n"] if dims["kind"] == "fixed" else dims["min"])
        self.tabulated_dims = tuple(e["n"] for e in info["optima"])
        self.customary_dims = tuple(dims.get("customary", [self.default_n]))
        self.paper_dims = tuple(info["paper_dims"])
        self.in_paper = self.n in self.paper_dims
        self.f_star_hedar_page = None if entry is None else entry["f_star_hedar_page"]
        self.optimum_source = source
        self.spec = self.name

    def describe(self) -> dict[str, Any]:
        """Core metadata plus the Hedar facts (id, family, printed optimum, sources)."""
        out = super().describe()
        out.update(
            {
                "hedar_id": self.hedar_id,
                "title": self.title,
                "family": self.family,
                "dims_kind": self.dims_kind,
                "tabulated_dims": list(self.tabulated_dims),
                "paper_dims": list(self.paper_dims),
                "in_paper": self.in_paper,
                "f_star_hedar_page": self.f_star_hedar_page,
                "optimum_source": self.optimum_source,
                "smooth": self.smooth,
                "gradient_note": self.gradient_note,
                "hedar_page": self.hedar_page,
                "hedar_matlab": self.hedar_matlab,
            }
        )
        return out


class BracketSumProblem(HedarProblem):
    """``f = sum_k s_k(x)^2`` over brackets ``s_k`` (the two Perm functions).

    A subclass yields ``(k, x^(k-1), s_k)`` from ``_brackets(X)`` and gives
    ``d s_k / d x_j = k * _slope(k, x^(k-1))_j``; value and gradient are then shared.
    """

    @abc.abstractmethod
    def _brackets(self, X: np.ndarray) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """Yield ``(k, x^(k-1), s_k)`` for ``k = 1..n``."""

    @abc.abstractmethod
    def _slope(self, k: int, previous: np.ndarray) -> np.ndarray:
        """``(d s_k / d x) / k`` from ``x^(k-1)``."""

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        f = np.zeros(X.shape[0])
        for _, _, s in self._brackets(X):
            f += s * s
        return f

    def _gradient(self, X: np.ndarray) -> np.ndarray:
        G = np.zeros_like(X)
        for k, previous, s in self._brackets(X):
            G += (2.0 * k) * s[:, None] * self._slope(k, previous)
        return G


def _bound(value: Any, n: int) -> Any:
    if isinstance(value, list):
        return [expression(v, n) for v in value]
    return expression(value, n)


def make_factory(cls: type[HedarProblem]) -> Callable[..., HedarProblem]:
    """A registry factory ``f(n=default) -> cls(n)`` whose signature shows the default ``n``.

    The first docstring line is the summary ``optframe list problems`` prints.
    """
    info = facts(cls.hedar_id)
    default = default_dimension(info["dims"])

    def factory(n: int = default) -> HedarProblem:
        return cls(n=n)

    factory.__name__ = factory.__qualname__ = cls.hedar_id
    factory.__module__ = cls.__module__
    factory.__doc__ = f"{_summary(cls, info)}\n\n{cls.__doc__ or ''}"
    factory.problem_class = cls  # type: ignore[attr-defined]
    return factory


def _summary(cls: type[HedarProblem], info: dict[str, Any]) -> str:
    dims = info["dims"]
    rule = {
        "fixed": f"n = {dims.get('n')}",
        "any": f"any n >= {dims.get('min')}",
        "multiple_of_4": "n a multiple of 4",
    }[dims["kind"]]
    if dims["kind"] == "fixed":
        known = f"f* = {info['optima'][0]['f_star']!r}"
    elif cls.closed_form_optimum is not HedarProblem.closed_form_optimum:
        known = "f* in closed form for every n"
    else:
        known = "exact f* for n = " + ", ".join(str(e["n"]) for e in info["optima"])
    return f"Hedar {info['title']} ({rule}; {known})"
