"""``auto``: the default method, a portfolio chosen from what the problem offers.

Like nevergrad's NGOpt it chooses by problem properties, never by problem name; unlike a
special case it is only a plan written in the chain language, so the stages it runs are the
ordinary ones and each shows in ``Result.stages``. :func:`plan` returns the spec, and
``optframe.make_algorithm("auto").plan_for(problem, max_evals)`` shows it for a given problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from optframe.algorithm import Outcome, Start
from optframe.chain import CompositeStage, RunContext, build_chain, run_items
from optframe.params import Params, param
from optframe.problem import Problem
from optframe.result import Result

#: The budget assumed when a run has none (then a time limit or the user's target ends it).
UNBOUNDED_PLAN_BUDGET = 100_000
#: The largest share of the budget one local search (or the axis scan) may spend.
LOCAL_SHARE = 0.1

LocalChoice = Literal["auto", "bfgs", "bobyqa", "powell", "sbplx", "lm", "lbfgsb", "descent"]
GlobalChoice = Literal["auto", "cmaes", "cma", "em"]
ProbeChoice = Literal["scan", "powell", "off"]


@dataclass(frozen=True)
class AutoParams(Params):
    local: LocalChoice = param(
        "auto",
        "the local stage (auto: bfgs with an analytic gradient, lm with residuals, "
        "lbfgsb on a smooth problem, bobyqa on a non-smooth one, else descent)",
    )
    explorer: GlobalChoice = param(
        "auto",
        "the restarted global stage (auto: cmaes, optframe's own CMA-ES with "
        "active covariance updates; cma: pycma's; em: EM sized by optframe.sizing)",
    )
    probe: ProbeChoice = param(
        "scan",
        "begin with a sample, then an axis scan (scan) or a Powell pass (powell) and "
        "the local stage; off: go straight to the restarts",
    )
    local_share: float = param(
        LOCAL_SHARE, "the largest share of the budget one local search may spend", low=0, high=1, low_open=True
    )
    sample: int = param(
        3,
        "points per dimension of the sample that picks a local search's start (at least 20, "
        "at most 5 % of the budget; one point with an analytic gradient)",
        low=1,
    )
    first: bool = param(
        True, "begin with the local stage from the start point (the box centre without one), before any sample"
    )


def plan(
    n: int,
    budget: float,
    *,
    has_gradient: bool,
    has_residuals: bool = False,
    smooth: bool | None = None,
    local: str = "auto",
    explorer: str = "auto",
    probe: str = "scan",
    local_share: float = LOCAL_SHARE,
    sample_per_dim: int = 3,
    first: bool = True,
) -> str:
    """The spec ``auto`` runs on an ``n``-dimensional box with ``budget`` evaluations.

    0. **First descent** (``first=True``): the local stage from the start point handed over (the
       user's ``x0``), else from the box centre, the point nearest in the worst case to a
       minimiser nothing is known about (DIRECT, MCS and SHGO also begin there). On a smooth
       unimodal function this alone reaches the target, in tens of evaluations.
    1. **Probe** (cheap, often enough): a uniform sample (``sample``, which hands its points on) of
       ``3 n`` points (at least 20, at most 5 % of the budget; one point when the gradient is
       analytic, since a local search then costs about as much as a sample), the local stage from
       its best point outside the critical distance of the basins searched so far, an axis scan (a grid along
       each axis, global in 1-D: it solves separable functions whatever their number of local
       minima; ``probe="powell"``: Powell's method instead), and the local stage again from the
       best point so far.
    2. **Restarts until the budget, target or time ends the run**: the global stage (optframe's
       own CMA-ES ``cmaes`` with active updates, population doubled at every restart as
       IPOP-CMA-ES does; ``explorer="cma"``: pycma's; ``"em"``: EM sized by
       :mod:`optframe.sizing`), the local stage from its best point, then
       an MLSL step (a fresh uniform sample, the local stage from its best point). Every local
       search has basin memory (:mod:`optframe.basins`): it is skipped when its start lies within
       MLSL's critical distance of a start or end point at least as good.

    Every local search (and the axis scan) may spend at most ``local_share`` of the budget: on
    ill-conditioned or noisy functions a local method can crawl for the whole budget where the
    global stage would solve it.

    The local stage: BFGS when the gradient is analytic (cheap and exact), Levenberg-Marquardt
    when the problem has residuals, L-BFGS-B on scipy's forward differences when the problem
    says it is smooth (``problem.smooth is True``), BOBYQA when it says it is not
    (``problem.smooth is False``: no finite differences, it copes with kinks and noise), and
    when it says nothing, :mod:`descent <optframe.algorithms.descent>`: L-BFGS-B on forward
    differences, then BOBYQA from its end unless its projected gradient vanished.
    """
    budget = UNBOUNDED_PLAN_BUDGET if not math.isfinite(budget) else budget
    refine = _local(local, has_gradient, has_residuals, smooth)
    cap = max(10 * n, int(local_share * budget))  # no local search may eat the budget (ill-conditioned, noisy f)
    sample = _sample_size(n, budget, has_gradient, sample_per_dim)
    steps = [_search(refine, cap)] if first else []
    if probe != "off":
        steps.append(_probe(probe, n, budget, local_share, cap, sample, _search(refine, cap)))
    # each restart: the global stage (fresh), the local stage from its best point, then an MLSL
    # step: a fresh uniform sample and the local stage from its best point, both skipped near known basins
    mlsl = f"sample(batch={sample})>{_search(refine, cap)}"
    steps.append(_restarts(_explorer(explorer), refine, cap, mlsl))
    return ">".join(steps)


def _sample_size(n: int, budget: float, has_gradient: bool, sample_per_dim: int) -> int:
    """The sample that picks each local search's start: 3 n points (at least 20, at most 5 % of
    the budget); with an analytic gradient a local search costs about as much as a sample, so it
    starts at once from one uniform point (MLSL's many cheap descents).
    """
    return 1 if has_gradient else int(min(max(20, sample_per_dim * n), max(1, 0.05 * budget)))


def _probe(probe: str, n: int, budget: float, local_share: float, cap: int, sample: int, search: str) -> str:
    """Step 1: the local search from a sample's best point, an axis scan (or Powell's method), and
    the local search again from the best point so far.
    """
    grid = int(min(64, max(8, local_share * budget / n - 30)))  # a sweep costs about local_share of the budget
    scan = f"axis_scan(grid={grid}, polish=10, budget={cap})" if probe == "scan" else f"powell(budget={cap})"
    return f"sample(batch={sample})>{search}>{scan}>{search}"


def _restarts(explore: str, refine: str, cap: int, mlsl: str) -> str:
    """The restarted global step: the explorer, the local stage from its best point, an MLSL step."""
    if explore in ("cmaes", "cma"):  # IPOP: the population doubles at every restart
        # active CMA (negative weights for the worst steps) as pycma does by default: fewer
        # evaluations on ill-conditioned functions, where auto trails BIPOP most
        stage = "cmaes(active=True)" if explore == "cmaes" else explore
        return f"({stage}>{_search(refine, cap)}>{mlsl})*(grow=2)"
    # EM's forces cost O(m^2 n): its population doubles up to 160 points only
    multi = "bobyqa" if refine == "descent" else refine  # (a composite stage has no top=)
    return f"(em(m=auto, max_iter=auto)>{multi}(top=3, memory=True, budget={cap})>{mlsl})*(grow=2, max_population=160)"


def _local(choice: str, has_gradient: bool, has_residuals: bool, smooth: bool | None) -> str:
    if choice == "lbfgsb":
        return "scipy:lbfgsb"
    if choice != "auto":
        return choice
    if has_residuals:
        return "lm"
    if has_gradient:
        return "bfgs"
    if smooth is True:
        return "scipy:lbfgsb"
    return "bobyqa" if smooth is False else "descent"


def _search(refine: str, cap: int) -> str:
    """One local search with basin memory, capped at ``cap`` evaluations."""
    if refine == "descent":  # a composite stage: its cap and memory are its own parameters
        return f"descent(cap={cap})"
    return f"{refine}(memory=True, budget={cap})"


def _explorer(choice: str) -> str:
    # optframe's own CMA-ES: numpy only, so always there, and its bookkeeping costs a few us a
    # point where pycma's ask/tell costs more than a cheap function (tests/benchmarks/test_cmaes_speed.py)
    return "cmaes" if choice == "auto" else choice


class Auto(CompositeStage[AutoParams]):
    """The default method: a portfolio planned from the problem's properties (see :func:`plan`).

    Uses the whole budget unless the run's target is reached (then it stops there): a first local
    search from the start point or the box centre, a probe (sample, local search, axis scan, local
    search), then restarts of a global stage with growing population, each followed by local
    searches away from the basins already searched.
    """

    role = "global"
    stochastic = True
    needs_finite_bounds = True

    def plan_for(self, problem: Problem, max_evals: float | None) -> str:
        """The spec this stage runs on ``problem`` with ``max_evals`` evaluations left."""
        p = self.params
        return plan(
            problem.n,
            math.inf if max_evals is None else max_evals,
            has_gradient=problem.has_gradient,
            has_residuals=problem.has_residuals,
            smooth=getattr(problem, "smooth", None),
            local=p.local,
            explorer=p.explorer,
            probe=p.probe,
            local_share=p.local_share,
            sample_per_dim=p.sample,
            first=p.first,
        )

    def run_in(
        self, run: RunContext, start: Start, rng: np.random.Generator
    ) -> tuple[Outcome | None, list[Result], bool]:
        ev = run.evaluator
        chain = build_chain(self.plan_for(ev.problem, ev.remaining))
        outcome, results, stopped, _ = run_items(chain, run, start, rng)
        return outcome, results, stopped
