"""Hybrid chains and the run driver.

A chain is data: a list of configured algorithms run in order on one evaluator (so they share
one budget and one set of counters); each stage starts from the previous stage's population
when it hands one over, and otherwise from the best point so far. ``em>mdfp`` is such a chain,
and a single algorithm is a chain of one stage.

Chain options, set in a stage's parentheses but read by the chain (not the algorithm):

* ``top=k``: a multi-start stage, run from each of the ``k`` best points handed over;
* ``budget=N``: the stage may spend at most ``N`` evaluations (exactly: the evaluator cuts a
  batch at the cap); when they are spent the chain goes on with the next stage;
* ``memory=True`` (or a number, MLSL's sigma): the stage does not start within the critical
  distance of a start or end point of an earlier ``memory`` stage of the run
  (:mod:`optframe.basins`); a stage left with no start is skipped.

A stage may also be a composite (:class:`CompositeStage`, e.g. a repeated group ``(em>bfgs)*``,
:mod:`optframe.restart`), which runs stages of its own on the same evaluator; every stage run it
makes is one entry of ``Result.stages``.

This module gathers the public names of chains (their old import path): the :class:`Chain`
itself and the running of its stages live in :mod:`optframe.stages`, building one from a spec
in :mod:`optframe.assemble`, restarts in :mod:`optframe.restart`, and the starts of
``top``/``memory`` stages in :mod:`optframe.multistart`.
"""

from .assemble import as_chain, build_chain
from .stages import CHAIN_OPTIONS, Chain, CompositeStage, RunContext, StageOptions, run_items

# The names plugins import from here.
__all__ = [
    "CHAIN_OPTIONS",
    "Chain",
    "CompositeStage",
    "RunContext",
    "StageOptions",
    "as_chain",
    "build_chain",
    "run_items",
]
