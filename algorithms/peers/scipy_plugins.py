"""The ``scipy`` algorithm family: ``scipy:<key>`` for every wrapped scipy.optimize solver.

Registered by the entry point ``scipy = "optframe.algorithms.peers.scipy_plugins:FAMILY"``.
See :mod:`optframe.algorithms.peers` for the naming and the accounting rules.
"""

from __future__ import annotations

from optframe.algorithm import Algorithm

from .scipy_global import GLOBAL
from .scipy_local import LOCAL

#: key -> Algorithm subclass; the registry names them ``"scipy:<key>"``.
FAMILY: dict[str, type[Algorithm]] = {**GLOBAL, **LOCAL}
