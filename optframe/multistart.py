"""Multi-start stages and basin memory: how a stage picks its starts.

``top=k`` runs a stage once from each of the ``k`` best points handed over and hands each
run's best on (:func:`multistart`); ``memory=`` keeps a stage from starting within the
critical distance of a basin an earlier stage of the run already descended (MLSL's rule,
:mod:`optframe.basins`): :func:`new_starts` filters the starts and :func:`remember` records
each local search's start and end. The driver is :func:`optframe.stages.run_stage`.
"""

from __future__ import annotations

import numpy as np

from .algorithm import Algorithm, Outcome, Start
from .basins import BasinMemory
from .evaluator import Evaluator
from .result import Stopping


def remember(memory: BasinMemory, start: Start, ev: Evaluator) -> None:
    """Record a local search's start (with its value when known) and its end (the scope's best)."""
    ranked = start.ranked()
    if ranked.points is not None and len(ranked.points) > 0:
        memory.add(ranked.points[0], None if ranked.values is None else float(ranked.values[0]))
    if ev.scope_x is not None:
        memory.add(ev.scope_x, ev.scope_f)


def new_starts(start: Start, memory: BasinMemory, ev: Evaluator, k: int) -> Start | None:
    """The (up to ``k``) best start points farther than the critical distance from every
    remembered basin point; ``None`` when there is none. An empty start stays empty.
    """
    ranked = start.ranked()
    points = ranked.points
    if points is None or len(points) == 0:
        return start
    values = [None] * len(points) if ranked.values is None else ranked.values.tolist()
    keep = [i for i, (x, f) in enumerate(zip(points, values, strict=True)) if memory.is_new(x, ev.nfev, f)][:k]
    if not keep:
        return None
    return Start(points[keep], None if ranked.values is None else ranked.values[keep])


class Refined:
    """The points refined so far by a multi-start stage (kept if a stop signal cuts it short)."""

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []
        self.values: list[float] = []
        self.reasons: list[str] = []

    def outcome(self, reason: str, detail: str = "") -> Outcome:
        counts = {r: self.reasons.count(r) for r in dict.fromkeys(self.reasons)}
        summary = ", ".join(f"{c} {r}" for r, c in counts.items())
        message = f"{len(self.reasons)} starts ({summary})" + (f"; {detail}" if detail else "")
        if not self.points:
            return Outcome(reason, message)
        return Outcome(reason, message, np.array(self.points), np.array(self.values))


def multistart(
    algorithm: Algorithm,
    top: int,
    ev: Evaluator,
    start: Start,
    rng: np.random.Generator,
    stopping: Stopping,
    refined: Refined,
    memory: BasinMemory | None = None,
) -> Outcome:
    """Run ``algorithm`` from each of the ``top`` best start points; hand over each one's best."""
    ranked = start.ranked()
    points: list[np.ndarray | None] = (
        [None] if ranked.points is None or len(ranked.points) == 0 else list(ranked.points[:top])
    )
    values = [None] * len(points) if ranked.values is None else list(ranked.values[:top])
    # not strict: an empty start with (empty) values gives one None point and no value, as before
    for x, f in zip(points, values, strict=False):
        ev.begin_scope()
        single = Start() if x is None else Start(x[None, :], None if f is None else np.array([f]))
        if memory is not None and x is not None and refined.reasons and not memory.is_new(x, ev.nfev, f):
            continue  # an earlier start of this stage ended near it, as good or better
        try:
            sub = algorithm.run(ev, single, rng, stopping)
        finally:
            if memory is not None:
                remember(memory, single, ev)
        refined.reasons.append(sub.stop_reason)
        scope_x = ev.scope_x
        if scope_x is not None and not (f is not None and f <= ev.scope_f):  # the run improved on its start
            refined.points.append(scope_x)
            refined.values.append(ev.scope_f)
        elif x is not None:  # the start is kept (from an empty start nothing was evaluated: nothing to hand over)
            refined.points.append(x)
            refined.values.append(np.inf if f is None else f)
    ev.begin_scope()
    last = refined.reasons[-1]
    converged = all(type(algorithm).declared_reason(r).category == "converged" for r in refined.reasons)
    return refined.outcome("converged" if converged else last)
