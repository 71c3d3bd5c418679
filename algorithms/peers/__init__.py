"""Peers: scipy.optimize and NLopt as algorithm plugins under optframe's evaluator.

The baselines users already have, run under the same evaluator, budget and seeds as
optframe's own algorithms, so that every comparison is fair:

* every evaluation goes through the run's :class:`~optframe.evaluator.Evaluator` (one counter,
  one budget, one best point), gradient calls included (``njev``);
* the budget stops the peer: scipy lets the evaluator's
  :class:`~optframe.errors.BudgetExhausted` propagate out of the solver; NLopt's callbacks
  store it, call ``force_stop`` and re-raise it after ``optimize`` returns;
* analytic gradients are passed whenever the problem has them;
* points are projected onto the box (:func:`optframe.bounds.project`) before they are
  evaluated, for the peers whose steps can leave it by a rounding error or by design;
* randomness comes from the run's generator (scipy receives it as ``rng``; NLopt's
  process-global generator is seeded from it with ``nlopt.srand`` before every run);
* success is the framework's judge, never the peer's own claim; the peer's message goes into
  the stage message and its reason for stopping maps onto :data:`optframe.result.STOP_REASONS`.

Naming
------
scipy (``scipy:<key>``, module :mod:`.scipy_plugins`)
    the global functions by their scipy name (``differential_evolution`` abbreviated ``de``):
    ``scipy:de``, ``scipy:dual_annealing``, ``scipy:shgo``, ``scipy:direct``,
    ``scipy:basinhopping``; the :func:`scipy.optimize.minimize` methods by their method name
    in lower case, words joined by ``_`` and acronym hyphens dropped: ``scipy:lbfgsb``
    (L-BFGS-B), ``scipy:slsqp``, ``scipy:powell``, ``scipy:nelder_mead``, ``scipy:trust_constr``.
NLopt (``nlopt:<key>``, module :mod:`.nlopt_plugins`)
    the NLopt algorithm constant in lower case, so the name says what NLopt runs:
    ``nlopt:gn_mlsl_lds``, ``nlopt:g_mlsl_lds``, ``nlopt:gn_crs2_lm``, ``nlopt:gn_isres``,
    ``nlopt:gn_direct_l``, ``nlopt:gn_esch``, ``nlopt:gn_ags`` (when the installed NLopt has
    it), ``nlopt:ld_lbfgs``, ``nlopt:ld_slsqp``, ``nlopt:ln_bobyqa``, ``nlopt:ln_neldermead``,
    ``nlopt:ln_sbplx``.

pycma (``cma``, ``cma:ipop``, ``cma:bipop``, module :mod:`.cma_es`, extra ``[cma]``)
    CMA-ES with no, IPOP or BIPOP restarts; a global stage that hands its best point and last
    generation on (``cma>bfgs``).

Local peers (``role = "local"``) start from the best point handed over by the previous stage,
so they compose with any global stage: ``em>scipy:lbfgsb``, ``scipy:de(polish=False)>nlopt:ln_bobyqa``.
"""
