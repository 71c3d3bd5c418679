"""Budget- and dimension-aware sizing of a global stage (``m="auto"``, ``max_iter="auto"``).

The rules, with their sources:

* **Population**: ``lambda = 4 + floor(3 ln n)``, the default population of CMA-ES (Hansen,
  "The CMA Evolution Strategy: A Tutorial", 2016, Table 1), never below ``floor`` (EM's 10
  points of Yin, Wang & Wei 2011, Sec. 3.1), so small problems keep the paper's population and
  large ones grow with ln n.
* **Iterations**: Birbil & Fang's rule of thumb of 25 iterations per dimension (quoted in the
  paper's Sec. 2.5), capped so that the stage spends at most ``share`` of the evaluations left
  in the run: a global stage is an explorer that should leave budget for refinement and
  restarts (as IPOP-CMA-ES restarts rather than running one long search), never at least one
  iteration.

The explicit parameters (``em(m=10, max_iter=30)``, the paper's ``em-mdfp``) never use these
rules; they apply only when a stage is asked for ``"auto"``.
"""

from __future__ import annotations

import math

#: The share of the evaluations left that an auto-sized global stage may spend.
DEFAULT_SHARE = 0.25


def population(n: int, floor: int = 10) -> int:
    """CMA-ES's default population ``4 + floor(3 ln n)``, at least ``floor``."""
    return max(floor, 4 + int(math.floor(3 * math.log(max(n, 1)))))


def iterations(
    n: int, m: int, remaining: float, share: float = DEFAULT_SHARE, per_dimension: int = 25, first: int | None = None
) -> int:
    """``per_dimension * n`` iterations, capped so that ``first + (m - 1) * iterations`` (the
    stage's cost: ``first`` evaluations at the start, ``m - 1`` per iteration) stays within
    ``share * remaining``; at least 1.
    """
    first = m if first is None else first
    cap = per_dimension * n
    if math.isfinite(remaining):
        affordable = (share * remaining - first) // max(m - 1, 1)
        cap = min(cap, int(affordable))
    return max(1, cap)
