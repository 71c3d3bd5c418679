"""Hedar's test suite for unconstrained global optimisation, as optframe problem plugins.

A.-R. Hedar, "Test Functions for Unconstrained Global Optimization" (Kyoto University):
33 functions, defined as in Hedar's own MATLAB files (where other sources disagree, Hedar's
code wins; the docstrings say where). Every problem has Hedar's domain as bounds, a vectorised
evaluation over ``(k, n)``, an analytic gradient, and the exact optimum (not the rounded
printed one) for every dimension in the data file, plus a closed form for any ``n`` where one
is known.

Registered as ``hedar:<id>`` through the entry point ``hedar = "optframe.problems.hedar:FAMILY"``;
each factory takes the dimension ``n`` as a keyword::

    >>> import optframe
    >>> p = optframe.make_problem("hedar:michalewicz(n=5)")
    >>> p.name, p.f_star
    ('hedar:michalewicz(n=5)', -4.687658179088146)

Modules group the functions by shape: :mod:`.bowl`, :mod:`.plate`, :mod:`.valley`,
:mod:`.steep`, :mod:`.multimodal`, :mod:`.polynomial` and :mod:`.kernel`. The facts (domains,
constants, optima) live in ``optframe/problems/data/hedar.json``.
"""

from __future__ import annotations

from collections.abc import Callable

from ._base import HedarProblem, load_facts, make_factory
from .bowl import Bohachevsky1, Bohachevsky2, Bohachevsky3, Perm0, Sphere, SumSquares, Trid
from .kernel import Hartmann3, Hartmann6, Shekel5, Shekel7, Shekel10
from .multimodal import Ackley, Branin, Griewank, Levy, Rastrigin, Schwefel, Shubert
from .plate import Booth, Matyas, PowerSum, Zakharov
from .polynomial import Beale, Colville, GoldsteinPrice, Perm, Powell
from .steep import Easom, Michalewicz
from .valley import DixonPrice, Hump, Rosenbrock

#: Every Hedar problem class, in the order of the data file (alphabetical by id).
PROBLEM_CLASSES: tuple[type[HedarProblem], ...] = (
    Ackley,
    Beale,
    Bohachevsky1,
    Bohachevsky2,
    Bohachevsky3,
    Booth,
    Branin,
    Colville,
    DixonPrice,
    Easom,
    GoldsteinPrice,
    Griewank,
    Hartmann3,
    Hartmann6,
    Hump,
    Levy,
    Matyas,
    Michalewicz,
    Perm,
    Perm0,
    Powell,
    PowerSum,
    Rastrigin,
    Rosenbrock,
    Schwefel,
    Shekel5,
    Shekel7,
    Shekel10,
    Shubert,
    Sphere,
    SumSquares,
    Trid,
    Zakharov,
)

#: id -> problem class.
CLASSES: dict[str, type[HedarProblem]] = {cls.hedar_id: cls for cls in PROBLEM_CLASSES}

#: id -> factory ``f(n=default) -> Problem``; the entry point registers it as ``hedar:<id>``.
FAMILY: dict[str, Callable[..., HedarProblem]] = {cls.hedar_id: make_factory(cls) for cls in PROBLEM_CLASSES}


def _check_complete() -> None:
    missing = set(load_facts()["functions"]) ^ set(CLASSES)
    if missing:  # a data file and code out of step is a packaging bug, not a user error
        raise ImportError(f"optframe.problems.hedar: data file and classes disagree on {sorted(missing)}")


_check_complete()

__all__ = [
    "CLASSES",
    "FAMILY",
    "PROBLEM_CLASSES",
    "HedarProblem",
    *(cls.__name__ for cls in PROBLEM_CLASSES),
]
