"""COCO's BBOB suite (the 24 noiseless functions, any instance) as optframe problem plugins.

Backed by COCO's own ``cocoex`` (package ``coco-experiment``, extra ``[bbob]``): the family adds
nothing to the numbers. Registered through the entry point ``bbob = "optframe.problems.bbob:FAMILY"``::

    bbob:f15(n=10, instance=3)       by function id, f1 ... f24
    bbob:rastrigin(n=5)              by COCO's name (NAMES), the same problem as bbob:f3(n=5)
    bbob:function(id=15, n=10, instance=3)   the id as a parameter (for generated specs)

Every problem has bounds ``[-5, 5]^n``, the instance's ``f_star`` and ``x_star`` (so the judge,
targets ``f - f*`` and ERT work) and its COCO group in ``describe()["group"]``. A study file can
ask for "functions 1-24 x dims x instances" with one ``suite = { name = "bbob", ... }`` entry
(:mod:`optframe.studies.study`), and ``optframe study report STORE --coco DIR`` writes the runs
in COCO's data format for ``cocopp`` (:mod:`optframe.studies.coco`).
"""

from __future__ import annotations

from collections.abc import Callable

from .problem import BOUND, GROUPS, NAMES, BBOBProblem, group_of


def _factory(function: int, alias: str | None = None) -> Callable[..., BBOBProblem]:
    def factory(n: int = 5, instance: int = 1) -> BBOBProblem:
        return BBOBProblem(function, n, instance)

    factory.__name__ = factory.__qualname__ = alias or f"f{function}"
    what = f"same as bbob:f{function}" if alias else f"COCO's {NAMES[function]}"
    factory.__doc__ = f"BBOB f{function} {NAMES[function]} ({group_of(function)}; {what}; any n >= 2, instance >= 1)"
    return factory


def function(id: int = 1, n: int = 5, instance: int = 1) -> BBOBProblem:  # noqa: A002 - COCO's word
    """BBOB function ``id`` (1-24), any n >= 2, instance >= 1 (the id as a parameter)."""
    return BBOBProblem(id, n, instance)


#: name -> factory; the entry point registers each as ``bbob:<name>``.
FAMILY: dict[str, Callable[..., BBOBProblem]] = {
    **{f"f{i}": _factory(i) for i in NAMES},
    **{name: _factory(i, name) for i, name in NAMES.items()},
    "function": function,
}

__all__ = ["BOUND", "FAMILY", "GROUPS", "NAMES", "BBOBProblem", "function", "group_of"]
