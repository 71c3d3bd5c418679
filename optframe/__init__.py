"""optframe: a pluggable framework for bounded global and local optimisation.

The core holds the contracts (:class:`Problem`, :class:`Evaluator`, :class:`Algorithm`,
:class:`Result`), the registry of plugins, hybrid chains and :func:`minimize`. Algorithms and
problems are plugins in ``optframe.algorithms`` and ``optframe.problems``, registered through
entry points.
"""

from .algorithm import Algorithm, Outcome, Start, require_stop_rule, start_point
from .assemble import as_chain, as_problem, build_chain
from .errors import (
    BoundsError,
    ObjectiveError,
    OutOfBoundsError,
    ParameterError,
    RegistryError,
    ShapeError,
    SpecError,
    UnknownNameError,
)
from .evaluator import Evaluator
from .minimize import minimize
from .params import Params, param
from .problem import FunctionProblem, Problem
from .registry import Alias, make_problem, register_algorithm, register_problem
from .result import IterationInfo, Result, Stopping, StopReason, declare_stop_reason
from .seeding import make_rng, seed_sequence
from .stages import Chain

__version__ = "0.1.0"

__all__ = [
    "Algorithm",
    "Alias",
    "BoundsError",
    "Chain",
    "Evaluator",
    "FunctionProblem",
    "IterationInfo",
    "ObjectiveError",
    "Outcome",
    "OutOfBoundsError",
    "ParameterError",
    "Params",
    "Problem",
    "RegistryError",
    "Result",
    "ShapeError",
    "SpecError",
    "Start",
    "StopReason",
    "Stopping",
    "UnknownNameError",
    "as_chain",
    "as_problem",
    "declare_stop_reason",
    "make_problem",
    "make_rng",
    "minimize",
    "param",
    "register_algorithm",
    "register_problem",
    "require_stop_rule",
    "seed_sequence",
    "start_point",
]


def make_algorithm(spec: str) -> Chain:
    """A configured chain from a spec string (one stage or many).

    Parameters
    ----------
    spec : str
        A spec string such as ``"em(m=10, max_iter=30)>mdfp(step=0.5)"``.

    Returns
    -------
    Chain
        The chain, ready for :func:`minimize` (``method=``).
    """
    return build_chain(spec)


__all__.append("make_algorithm")
