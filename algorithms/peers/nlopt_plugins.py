"""The ``nlopt`` algorithm family: NLopt's optimisers as optframe stages (``nlopt:<key>``).

Registered by the entry point ``nlopt = "optframe.algorithms.peers.nlopt_plugins:FAMILY"``;
the key is the NLopt algorithm constant in lower case (``GN_CRS2_LM`` -> ``nlopt:gn_crs2_lm``).

Accounting
    NLopt calls the objective through :class:`_Objective`, which evaluates through the run's
    evaluator (the gradient-based ``LD_*`` algorithms get ``evaluator.value_and_grad``: analytic
    when the problem has a gradient, else the evaluator's counted central differences). NLopt
    turns exceptions raised inside callbacks into its own errors, so the objective stores any
    exception (the evaluator's :class:`~optframe.errors.StopRun` signals and real errors alike),
    calls ``opt.force_stop()``, answers without touching the evaluator from then on (some
    algorithms call the objective again after a forced stop), and the stored exception is
    re-raised once ``opt.optimize`` returns or raises.

Seeding and concurrency
    NLopt's random generator is process-global. Every run seeds it with ``nlopt.srand`` from the
    run's generator just before ``optimize``, so a run is reproducible from its seed, but **two
    NLopt runs must not share a process concurrently** (threads): they would draw from one
    global stream. Run them in separate processes (the studies' process pool does).

Iterations
    NLopt exposes no iterations: these stages mark none (``nit`` stays 0, iteration callbacks
    are not called, and the run's ``max_iter`` does not apply). Use ``max_evals``/``maxeval``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, TypeVar

import nlopt
import numpy as np

from optframe.algorithm import Algorithm, Outcome, Start, require_stop_rule, start_point
from optframe.evaluator import Evaluator
from optframe.params import Params, param
from optframe.result import Stopping

from ._common import Projected

#: NLopt's result codes -> optframe stop reasons (NLopt's SUCCESS is a generic "converged").
_REASONS = {
    nlopt.SUCCESS: "converged",
    nlopt.STOPVAL_REACHED: "target",
    nlopt.FTOL_REACHED: "ftol",
    nlopt.XTOL_REACHED: "xtol",
    nlopt.MAXEVAL_REACHED: "budget",
    nlopt.MAXTIME_REACHED: "time",
    nlopt.ROUNDOFF_LIMITED: "stalled",
    nlopt.FAILURE: "stalled",
}
_CODE_NAMES = {
    getattr(nlopt, k): k
    for k in (
        "SUCCESS",
        "STOPVAL_REACHED",
        "FTOL_REACHED",
        "XTOL_REACHED",
        "MAXEVAL_REACHED",
        "MAXTIME_REACHED",
        "FAILURE",
        "INVALID_ARGS",
        "OUT_OF_MEMORY",
        "ROUNDOFF_LIMITED",
        "FORCED_STOP",
    )
}

#: What an objective answers once a stop is pending (NLopt is about to return; never used as a result).
_AFTER_STOP = 1e300

LocalName = Literal["ln_bobyqa", "ln_cobyla", "ln_neldermead", "ln_sbplx", "ld_lbfgs", "ld_slsqp", "ld_mma"]


class _Objective:
    """NLopt's ``f(x, grad)`` on the evaluator; stores the first exception and force-stops NLopt."""

    def __init__(self, ev: Evaluator, opt: Any):
        self.ev = ev
        self.projected = Projected(ev)
        self.opt = opt
        self.pending: BaseException | None = None

    def __call__(self, x: np.ndarray, grad: np.ndarray) -> float:
        if self.pending is None:
            try:
                if grad.size > 0:
                    f, g = self.projected.fun_and_grad(x)
                    grad[:] = g
                    return f
                return self.projected.fun(x)
            except Exception as exc:  # StopRun or a real error: stored, re-raised after optimize()
                self.pending = exc
                self.opt.force_stop()
        if grad.size > 0:
            grad[:] = 0.0
        return self.ev.best_f if math.isfinite(self.ev.best_f) else _AFTER_STOP


@dataclass(frozen=True)
class NloptParams(Params):
    """Stopping criteria every NLopt stage has (NLopt's defaults are all off)."""

    maxeval: int | None = param(None, "NLopt's own evaluation cap (None: none; the run's budget stops it)", low=1)
    ftol_rel: float | None = param(None, "stop when f changes by less than ftol_rel * |f|", low=0, low_open=True)
    xtol_rel: float | None = param(None, "stop when x changes by less than xtol_rel * |x|", low=0, low_open=True)
    ftol_abs: float | None = param(None, "stop when f changes by less than ftol_abs", low=0, low_open=True)


NP = TypeVar("NP", bound=NloptParams)


class NloptAlgorithm(Algorithm[NP]):
    """Base of the NLopt stages: subclasses set ``algorithm`` (the NLopt constant's name).

    ``run`` seeds NLopt's process-global generator from ``rng`` (``nlopt.srand``) just before
    ``optimize``: never run two NLopt stages concurrently in one process (threads).
    """

    algorithm: ClassVar[str] = ""
    params_type = NloptParams

    def run(self, evaluator: Evaluator, start: Start, rng: np.random.Generator, stopping: Stopping) -> Outcome:
        opt = nlopt.opt(getattr(nlopt, self.algorithm), evaluator.n)
        opt.set_lower_bounds(np.asarray(evaluator.lower, dtype=float))
        opt.set_upper_bounds(np.asarray(evaluator.upper, dtype=float))
        self._stopping(opt)
        self._configure(opt, evaluator)
        objective = _Objective(evaluator, opt)
        opt.set_min_objective(objective)
        x0 = self._x0(start, evaluator, rng)
        nlopt.srand(int(rng.integers(2**32)))  # process-global: see the module docstring
        code = _optimize(opt, objective, x0)
        name = _CODE_NAMES.get(code, str(code))
        return Outcome(_REASONS.get(code, "stalled"), f"NLopt {self.algorithm} returned {name}")

    def _stopping(self, opt: Any) -> None:
        p = self.params
        if p.maxeval is not None:
            opt.set_maxeval(p.maxeval)
        if p.ftol_rel is not None:
            opt.set_ftol_rel(p.ftol_rel)
        if p.xtol_rel is not None:
            opt.set_xtol_rel(p.xtol_rel)
        if p.ftol_abs is not None:
            opt.set_ftol_abs(p.ftol_abs)

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        """Algorithm-specific settings (population, local optimiser, initial step)."""

    def _x0(self, start: Start, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError


def _optimize(opt: Any, objective: _Objective, x0: np.ndarray) -> int:
    """``opt.optimize(x0)``; re-raises what the objective stored; returns NLopt's result code."""
    try:
        opt.optimize(x0)
    except (nlopt.ForcedStop, nlopt.RoundoffLimited):
        pass
    except Exception:
        # NLopt may re-raise the objective's exception itself, or report a generic failure.
        if objective.pending is None and opt.last_optimize_result() != nlopt.FAILURE:
            raise
    if objective.pending is not None:
        raise objective.pending
    return int(opt.last_optimize_result())


# --------------------------------------------------------------------------- global stages
@dataclass(frozen=True)
class NloptGlobalParams(NloptParams):
    population: int | None = param(None, "population / points per iteration (None: NLopt's default)", low=1)


class NloptGlobal(NloptAlgorithm[NP]):
    """Base of the global NLopt stages: finite bounds; x0 = best start point or a uniform draw."""

    role = "global"
    stochastic = True
    params_type = NloptGlobalParams

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        require_stop_rule(ev, self.name, self.params.maxeval)
        population = getattr(self.params, "population", None)  # DIRECT-L and AGS have none
        if population is not None:
            opt.set_population(population)

    def _x0(self, start: Start, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        return start_point(ev, start, rng)


@dataclass(frozen=True)
class MlslParams(NloptGlobalParams):
    local: LocalName | None = param(None, "local optimiser (None: NLopt's default, LN_COBYLA for GN_MLSL_LDS)")
    local_ftol_rel: float | None = param(1e-10, "the local optimiser's ftol_rel", low=0, low_open=True)
    local_xtol_rel: float | None = param(1e-6, "the local optimiser's xtol_rel", low=0, low_open=True)


MP = TypeVar("MP", bound=MlslParams)


class _Mlsl(NloptGlobal[MP]):
    params_type = MlslParams

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        super()._configure(opt, ev)
        p = self.params
        if p.local is not None:
            local = nlopt.opt(getattr(nlopt, p.local.upper()), ev.n)
            if p.local_ftol_rel is not None:
                local.set_ftol_rel(p.local_ftol_rel)
            if p.local_xtol_rel is not None:
                local.set_xtol_rel(p.local_xtol_rel)
            opt.set_local_optimizer(local)


class GnMlslLds(_Mlsl[MlslParams]):
    """NLopt GN_MLSL_LDS: multi-level single linkage (Kan & Timmer 1987) on a Sobol' sequence.

    Local optimiser configurable with ``local`` (NLopt's default LN_COBYLA when None).
    """

    name = "nlopt:gn_mlsl_lds"
    algorithm = "GN_MLSL_LDS"


@dataclass(frozen=True)
class GMlslParams(MlslParams):
    local: LocalName = param("ld_lbfgs", "local optimiser (G_MLSL_LDS requires one)")


class GMlslLds(_Mlsl[GMlslParams]):
    """NLopt G_MLSL_LDS: MLSL on a Sobol' sequence with a user-chosen local optimiser.

    ``local`` names it (default LD_LBFGS: the analytic gradient, else the evaluator's counted
    central differences).
    """

    name = "nlopt:g_mlsl_lds"
    algorithm = "G_MLSL_LDS"


class GnCrs2Lm(NloptGlobal[NloptGlobalParams]):
    """NLopt GN_CRS2_LM: controlled random search with local mutation (Kaelo & Ali 2006)."""

    name = "nlopt:gn_crs2_lm"
    algorithm = "GN_CRS2_LM"


class GnIsres(NloptGlobal[NloptGlobalParams]):
    """NLopt GN_ISRES: improved stochastic ranking evolution strategy (Runarsson & Yao 2005)."""

    name = "nlopt:gn_isres"
    algorithm = "GN_ISRES"


class GnEsch(NloptGlobal[NloptGlobalParams]):
    """NLopt GN_ESCH: the evolutionary algorithm of da Silva Santos et al. (2010)."""

    name = "nlopt:gn_esch"
    algorithm = "GN_ESCH"


@dataclass(frozen=True)
class DeterministicGlobalParams(NloptParams):
    """Global stages without a population setting."""


class GnDirectL(NloptGlobal[DeterministicGlobalParams]):
    """NLopt GN_DIRECT_L: locally biased DIRECT (Gablonsky & Kelley 2001); deterministic."""

    name = "nlopt:gn_direct_l"
    algorithm = "GN_DIRECT_L"
    stochastic = False


class GnAgs(NloptGlobal[DeterministicGlobalParams]):
    """NLopt GN_AGS: the AGS space-filling-curve global search (Sergeyev et al.); deterministic."""

    name = "nlopt:gn_ags"
    algorithm = "GN_AGS"
    stochastic = False


# --------------------------------------------------------------------------- local stages
@dataclass(frozen=True)
class NloptLocalParams(NloptParams):
    ftol_rel: float | None = param(1e-12, "stop when f changes by less than ftol_rel * |f|", low=0, low_open=True)
    xtol_rel: float | None = param(1e-8, "stop when x changes by less than xtol_rel * |x|", low=0, low_open=True)
    initial_step: float | None = param(
        None, "initial step of the derivative-free methods (None: NLopt's heuristic)", low=0, low_open=True
    )


class NloptLocal(NloptAlgorithm[NloptLocalParams]):
    """Base of the local NLopt stages: start at the best start point (or the box centre)."""

    role = "local"
    stochastic = False
    needs_finite_bounds = False

    def _configure(self, opt: Any, ev: Evaluator) -> None:
        if self.params.initial_step is not None:
            opt.set_initial_step(self.params.initial_step)

    def _x0(self, start: Start, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        return start_point(ev, start)


class LdLbfgs(NloptLocal):
    """NLopt LD_LBFGS: limited-memory BFGS (Nocedal 1980, Liu & Nocedal 1989), bounded."""

    name = "nlopt:ld_lbfgs"
    algorithm = "LD_LBFGS"


class LdSlsqp(NloptLocal):
    """NLopt LD_SLSQP: sequential least-squares quadratic programming (Kraft 1988)."""

    name = "nlopt:ld_slsqp"
    algorithm = "LD_SLSQP"


class LnBobyqa(NloptLocal):
    """NLopt LN_BOBYQA: bounded quadratic-model trust region without derivatives (Powell 2009)."""

    name = "nlopt:ln_bobyqa"
    algorithm = "LN_BOBYQA"


class LnNewuoa(NloptLocal):
    """NLopt LN_NEWUOA_BOUND: NEWUOA's quadratic models without derivatives (Powell 2006), bounded.

    Not a registered peer: the base of the ``newuoa`` local stage.
    """

    name = "nlopt:ln_newuoa_bound"
    algorithm = "LN_NEWUOA_BOUND"


class LnNelderMead(NloptLocal):
    """NLopt LN_NELDERMEAD: Nelder-Mead simplex with NLopt's bound handling."""

    name = "nlopt:ln_neldermead"
    algorithm = "LN_NELDERMEAD"


class LnSbplx(NloptLocal):
    """NLopt LN_SBPLX: Subplex (Rowan 1990), Nelder-Mead on subspaces."""

    name = "nlopt:ln_sbplx"
    algorithm = "LN_SBPLX"


def _available(cls: type[NloptAlgorithm[Any]]) -> bool:
    """Whether the installed NLopt has the algorithm (GN_AGS needs a C++ build option)."""
    return hasattr(nlopt, cls.algorithm)


_ALL: list[type[NloptAlgorithm[Any]]] = [
    GnMlslLds,
    GMlslLds,
    GnCrs2Lm,
    GnIsres,
    GnDirectL,
    GnEsch,
    GnAgs,
    LdLbfgs,
    LdSlsqp,
    LnBobyqa,
    LnNelderMead,
    LnSbplx,
]

#: key -> Algorithm subclass; the registry names them ``"nlopt:<key>"``.
FAMILY: dict[str, type[Algorithm]] = {cls.name.split(":", 1)[1]: cls for cls in _ALL if _available(cls)}
