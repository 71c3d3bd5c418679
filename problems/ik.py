"""The old import path of the IK toolkit: ``optframe.problems.ik`` is ``optframe.ik``.

The toolkit (arms, the robot catalog, the paper's objective, ``solve_ik``) is the wing ``ik/``,
installed as :mod:`optframe.ik`; its ``ik:`` problem family is registered from there. This
module keeps ``from optframe.problems.ik import ...`` working for code written before the move
(submodules such as ``optframe.problems.ik.arm`` are now ``optframe.ik.arm``).
"""

# mypy reads the folders, and ik/ is optframe.ik only once installed: the wing itself is checked
# as the folder ik/, so this re-export is the one place mypy cannot follow.
from optframe.ik import *  # type: ignore[import-not-found]  # noqa: F403 (the whole public API, by design)
from optframe.ik import __all__  # noqa: F401
