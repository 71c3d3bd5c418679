"""Registered hybrids: names for configured chains such as the paper's EM-MDFP.

Any global stage composes with any local stage by spec without a name (``em>bfgs``,
``em>dfp``, ``em>ccd``, ``random_search>bfgs``, ``em(m=20)>mdfp(step=0.5)``); the aliases here
fix the paper's protocols under a name.
"""

from __future__ import annotations

from optframe.registry import Alias

#: Yin, Wang & Wei (2011), Sec. 3.1, Tables 2-3: EM with m = 10 points and 30 iterations, then
#: MDFP from EM's best point with lambda ~ U(0, 1) drawn once and epsilon = 1e-6.
EM_MDFP = Alias(
    "em(m=10, max_iter=30)>mdfp",
    doc="EM-MDFP of Yin, Wang & Wei (2011), Tables 2-3: EM (m = 10, 30 iterations, Eqs. 5-8) then "
    "MDFP (Steps 1-17, lambda ~ U(0, 1), epsilon = 1e-6). For Trid(6) and Michalewicz(5) the "
    "paper uses 100 EM iterations: em(m=10, max_iter=100)>mdfp.",
)

#: The paper's inverse-kinematics protocol (Sec. 3.2, Example 1): EM stops at e < 0.1 instead of
#: an iteration count (capped at Birbil & Fang's 25 n iterations), then MDFP.
EM_MDFP_IK = Alias(
    "em(m=10, max_iter=None, target=0.1)>mdfp",
    doc="EM-MDFP for inverse kinematics (Yin, Wang & Wei 2011, Sec. 3.2): EM (m = 10) until its best "
    "error is <= 0.1 (at most 25 n iterations), then MDFP (lambda ~ U(0, 1), epsilon = 1e-6).",
)

__all__ = ["EM_MDFP", "EM_MDFP_IK"]
