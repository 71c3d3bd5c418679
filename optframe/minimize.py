"""``optframe.minimize``: the one obvious entry point, in the spirit of ``scipy.optimize.minimize``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .algorithm import Algorithm
from .assemble import as_chain, as_problem
from .errors import BoundsError, ParameterError, suggest
from .problem import FunctionProblem, Problem
from .result import IterationInfo, Result, Stopping
from .seeding import SeedLike
from .stages import Chain

#: The method used when none is given: ``auto``, a portfolio planned from the problem's
#: properties (optframe.algorithms.auto: a probe, then restarts of a global stage each followed
#: by a local search away from known basins) that spends the whole budget unless a target is met.
#: The paper's EM-MDFP stays available as "em-mdfp".
DEFAULT_METHOD = "auto"
#: The evaluation budget used when none is given.
DEFAULT_MAX_EVALS = 10_000

_STOPPING_OPTIONS = ("max_iter", "gtol", "target", "max_time")
_RUN_OPTIONS = ("nonfinite", "success_atol", "vectorized")
#: Keywords of ``scipy.optimize.minimize`` and what optframe does with them (see _scipy_keywords).
_SCIPY_OPTIONS = {
    "maxiter": "max_iter",
    "maxfev": "max_evals",
    "maxfun": "max_evals",
    "maxeval": "max_evals",
    "gtol": "gtol",
}
_REFUSED = {
    "hess": "optframe uses gradients only (jac); a Hessian is not used",
    "hessp": "optframe uses gradients only (jac); a Hessian is not used",
    "constraints": "optframe minimises over a box (bounds) only; general constraints are not supported",
}


def minimize(
    fun: Callable[..., Any] | Problem | str,
    bounds: Any = None,
    method: str | Algorithm | Chain = DEFAULT_METHOD,
    x0: Any = None,
    jac: Callable[..., Any] | bool | None = None,
    seed: SeedLike = None,
    max_evals: int | None = DEFAULT_MAX_EVALS,
    callback: Callable[[IterationInfo], Any] | None = None,
    **options: Any,
) -> Result:
    """Minimise ``fun`` over a box.

    Parameters
    ----------
    fun : callable, Problem or str
        A callable ``fun(x) -> float`` (with ``bounds``), a :class:`Problem`, or a registry name
        such as ``"hedar:michalewicz(n=5)"``.
    bounds : sequence of (min, max) pairs or ``scipy.optimize.Bounds``
        Required for a callable; comes from the problem otherwise.
    method : str, Algorithm or Chain
        A registered name or a spec string chaining them (``"em(m=10)>mdfp(step=0.5)"``,
        ``"(cmaes>bfgs)*"`` restarted until the budget ends); ``optframe list algorithms`` shows
        each with its parameters. The built-ins: ``auto`` (the default, a portfolio planned
        from the problem); the paper's ``em``, ``mdfp`` and ``em-mdfp`` (``em-mdfp-ik`` for IK);
        quasi-Newton ``dfp``, ``bfgs``, ``lm``; ``ccd``, ``axis_scan``; ``cmaes``,
        ``random_search``, ``sample``; derivative-free ``bobyqa``, ``newuoa``, ``sbplx``,
        ``cobyqa``, ``powell``, ``descent``; peers ``scipy:<method>`` (``de``,
        ``dual_annealing``, ``shgo``, ``direct``, ``basinhopping``, ``lbfgsb``, ...),
        ``nlopt:<algorithm>`` (``gn_direct_l``, ``gn_mlsl_lds``, ``ln_bobyqa``, ...),
        ``cma``, ``cma:ipop``, ``cma:bipop`` (pycma) and the CEC winners ``minion:jso``,
        ``minion:lsrtde``, ``minion:nlshade_rsp``, ``minion:arrde``, ``minion:lshade``,
        ``minion:j2020``, ``minion:imode``, ``minion:bipop_acmaes`` (minionpy; both in the
        ``[peers]`` extra).
    x0 : array_like, optional
        A start point ``(n,)`` or population ``(m, n)``, inside the bounds.
    jac : callable or True, optional
        Gradient of a callable ``fun`` (True: ``fun`` returns ``(f, g)``).
    seed : int, SeedSequence or Generator, optional
        The run's random stream (``None``: fresh entropy).
    max_evals : int or None
        Evaluation budget (None: no budget; then an iteration cap or time limit should be set).
    callback : callable, optional
        ``callback(IterationInfo)`` after each iteration; return True to stop.
    **options
        Stopping rules ``max_iter``, ``gtol``, ``target``, ``max_time``; run options
        ``nonfinite`` ("stop" or "inf"), ``success_atol``, ``vectorized`` (for a callable),
        ``f_star`` (the known optimal value of a callable: it gives ``success`` a judge);
        any other keyword is a parameter of ``method`` when it is a single algorithm.
        scipy's keywords work as a scipy user expects: ``args`` (extra arguments of ``fun``
        and ``jac``), ``tol`` (the gradient tolerance ``gtol``), ``options={"maxiter": ...,
        "maxfev": ..., "gtol": ..., "disp": False}``; ``hess`` and ``constraints`` are refused
        with the reason.

    Returns
    -------
    Result
        The best point and value, the counts, ``stop_reason``, the trace, for a chain ``stages``,
        and ``success``: the problem's own judge (``|fun - f_star| <= atol`` with a known
        optimum or ``f_star=``), else ``fun <= target`` with a ``target``, else None (nothing
        then tells a global minimum; ``stop_reason`` says why the run ended).

    Examples
    --------
    >>> import numpy as np, optframe
    >>> res = optframe.minimize(lambda x: float(np.sum((x - 0.3) ** 2)), [(-1, 1)] * 3, seed=1, max_evals=500)
    >>> bool(abs(res.fun) < 1e-10), res.nfev <= 500
    (True, True)
    >>> res = optframe.minimize("hedar:branin", method="em-mdfp", seed=1, max_evals=3000)
    >>> res.success, round(res.fun, 6), res.stop_reason  # Branin's minimum is 5 / (4 pi) = 0.397887
    (True, 0.397887, 'gtol')
    """
    max_evals = _scipy_keywords(options, max_evals)
    problem = _problem_of_call(fun, bounds, jac, options)
    method_chain = as_chain(method)
    _check_unknown(options, method_chain)
    stopping = Stopping(max_evals=max_evals, **{k: options.pop(k) for k in _STOPPING_OPTIONS if k in options})
    run_options = {k: options.pop(k) for k in _RUN_OPTIONS if k in options}
    chain = _with_parameters(method_chain, options)
    return chain.run(problem, x0=x0, seed=seed, stopping=stopping, callback=callback, **run_options)


def _problem_of_call(fun: Any, bounds: Any, jac: Any, options: dict[str, Any]) -> Problem:
    """The problem of a call, taking scipy's ``args`` and the ``vectorized`` and ``f_star``
    options out of ``options``.
    """
    if "args" in options:
        fun, jac = _with_args(fun, jac, options.pop("args"))
    vectorized = bool(options.pop("vectorized", False))
    f_star = options.pop("f_star", None)
    return _problem(fun, bounds, jac, vectorized, f_star)


def _problem(fun: Any, bounds: Any, jac: Any, vectorized: bool, f_star: Any) -> Problem:
    """The problem of a call; bounds (or jac, f_star) given with a registry problem are refused,
    never ignored: the registry problem's box, gradient and optimum are its own.
    """
    if isinstance(fun, str) and (bounds is not None or jac is not None or f_star is not None):
        given = ", ".join(k for k, v in (("bounds", bounds), ("jac", jac), ("f_star", f_star)) if v is not None)
        problem = as_problem(fun)
        lo, up = problem.bounds
        raise BoundsError(
            f"{given} given with the registry problem {fun!r}, whose box is [{lo.min():g}, {up.max():g}] per "
            f"variable{' (bounds differ by variable)' if np.ptp(lo) or np.ptp(up) else ''}: the registry problem "
            "defines its own bounds, gradient and optimum; to search another box, wrap its function: "
            "minimize(lambda x: p.evaluate(x), bounds, ...) with p = optframe.make_problem(spec)"
        )
    if f_star is None or isinstance(fun, Problem):
        if f_star is not None:
            raise TypeError(f"f_star comes from the problem {fun.name!r}; do not pass it too")
        return as_problem(fun, bounds, jac=jac, vectorized=vectorized)
    if isinstance(f_star, bool) or not isinstance(f_star, (int, float)) or not np.isfinite(f_star):
        raise ParameterError(f"f_star must be a finite number, got {f_star!r}")
    return FunctionProblem(fun, bounds, jac=jac, vectorized=vectorized, f_star=float(f_star))


def _scipy_keywords(options: dict[str, Any], max_evals: int | None) -> int | None:
    """Translate scipy's ``tol``, ``options`` and ``disp`` in place; refuse what has no meaning here."""
    for key, why in _REFUSED.items():
        if key in options:
            raise ParameterError(f"{key}= is not supported: {why}")
    if "tol" in options:  # scipy's tol sets the method's tolerance: the gradient norm for BFGS and kin
        if "gtol" in options:
            raise ParameterError("give tol (scipy's name) or gtol, not both")
        options["gtol"] = options.pop("tol")
    _disp(options.pop("disp", None), "disp")
    extra = options.pop("options", None)
    if extra is None:
        return max_evals
    if not isinstance(extra, dict):
        raise ParameterError(f"options must be a dict like scipy's options={{'maxiter': 100}}, got {extra!r}")
    for key, value in extra.items():
        if key == "disp":
            _disp(value, "options['disp']")
            continue
        name = _SCIPY_OPTIONS.get(key)
        if name is None:
            raise ParameterError(
                f"options[{key!r}] has no optframe meaning; scipy's options understood here: "
                f"{', '.join(sorted(_SCIPY_OPTIONS))}, disp (pass optframe's own as keywords)"
            )
        if name == "max_evals":
            max_evals = value
        elif name in options:
            raise ParameterError(f"{name} is given twice: as a keyword and as options[{key!r}]")
        else:
            options[name] = value
    return max_evals


def _disp(value: Any, where: str) -> None:
    if value:
        raise ParameterError(
            f"{where}={value!r}: optframe prints nothing during a run; print(result) at the end, "
            "or pass callback= to watch the iterations"
        )


def _with_args(fun: Any, jac: Any, args: Any) -> tuple[Any, Any]:
    """scipy's ``args``: extra positional arguments of ``fun`` (and of a callable ``jac``)."""
    if not callable(fun) or isinstance(fun, Problem):
        raise ParameterError("args= passes extra arguments to a callable fun; a Problem or a registry name takes none")
    extra = args if isinstance(args, tuple) else (args,)

    def bound(x: Any) -> Any:
        return fun(x, *extra)

    bound.__name__ = getattr(fun, "__name__", "function")
    if callable(jac) and not isinstance(jac, bool):

        def bound_jac(x: Any) -> Any:
            return jac(x, *extra)

        return bound, bound_jac
    return bound, jac


def _check_unknown(options: dict[str, Any], chain: Chain) -> None:
    """A keyword that is neither a run option nor a parameter of any stage: name the closest."""
    known = {
        *_STOPPING_OPTIONS,
        *_RUN_OPTIONS,
        "max_evals",
        "callback",
        "seed",
        "x0",
        "jac",
        "bounds",
        "method",
        "args",
        "tol",
        "options",
        "f_star",
    }
    params = {f.name for stage in chain.stages for f in _fields(stage)}
    for key in options:
        if key not in known and key not in params:
            raise ParameterError(suggest(key, known | params, "option"))


def _fields(stage: Algorithm) -> tuple[Any, ...]:
    import dataclasses

    return dataclasses.fields(stage.params)


def _with_parameters(chain: Chain, params: dict[str, Any]) -> Chain:
    """Apply leftover keyword options as the parameters of a one-stage method."""
    if not params:
        return chain
    if len(chain.stages) != 1:
        raise ParameterError(
            f"options {sorted(params)} are ambiguous for the chain {chain.spec!r} (parameters of its stages): "
            "set them in the spec, e.g. 'em(m=20)>mdfp(step=0.5)'"
        )
    return Chain([chain.stages[0].configured(**params)])
