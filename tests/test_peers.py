"""The scipy.optimize and NLopt peers (optframe.algorithms.peers) under optframe's evaluator.

The conformance suite (tests/test_conformance.py) already runs every registered peer on a 3-D
sphere; these tests add what is specific to wrapping someone else's solver: each wrapper
reaches the optimum of a 2-D Hedar function, a budget of 50 stops every peer at 50 or fewer
evaluations counted independently of the evaluator, starts on the boundary stay inside the box,
seeds (NLopt's process-global generator included) reproduce runs, gradients are passed and
counted, stop signals and errors get out of the peers, and success is the framework's verdict.
"""

from __future__ import annotations

import math

import nlopt
import numpy as np
import pytest

import optframe
from optframe import Stopping
from optframe.algorithms.peers import nlopt_plugins, scipy_plugins
from optframe.errors import BudgetExhausted, ObjectiveError, ParameterError
from optframe.evaluator import Evaluator
from optframe.problem import SUCCESS_ATOL
from optframe.registry import algorithms
from optframe.result import STOP_REASONS

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")  # scipy's BFGS/DE notices

PEERS = sorted(n for n in algorithms.names() if n.startswith(("scipy:", "nlopt:")))
EXPECTED = {
    "scipy:de",
    "scipy:dual_annealing",
    "scipy:shgo",
    "scipy:direct",
    "scipy:basinhopping",
    "scipy:lbfgsb",
    "scipy:slsqp",
    "scipy:powell",
    "scipy:nelder_mead",
    "scipy:trust_constr",
    "nlopt:gn_mlsl_lds",
    "nlopt:g_mlsl_lds",
    "nlopt:gn_crs2_lm",
    "nlopt:gn_isres",
    "nlopt:gn_direct_l",
    "nlopt:gn_esch",
    "nlopt:ld_lbfgs",
    "nlopt:ld_slsqp",
    "nlopt:ln_bobyqa",
    "nlopt:ln_neldermead",
    "nlopt:ln_sbplx",
} | ({"nlopt:gn_ags"} if hasattr(nlopt, "GN_AGS") else set())
GRADIENT_BASED = ["scipy:lbfgsb", "scipy:slsqp", "scipy:trust_constr", "nlopt:ld_lbfgs", "nlopt:ld_slsqp"]


class Counted(optframe.Problem):
    """A Hedar problem whose calls are recorded independently of the evaluator."""

    def __init__(self, spec: str):
        inner = optframe.make_problem(spec)
        super().__init__(inner.lower, inner.upper, name=inner.name, f_star=inner.f_star, x_star=inner.x_star)
        self.inner = inner
        self.points: list[np.ndarray] = []
        self.grad_calls = 0

    def _evaluate(self, X):
        self.points.append(X.copy())
        return self.inner._evaluate(X)

    def judge(self, x, fun, atol=SUCCESS_ATOL):
        return self.inner.judge(x, fun, atol)

    @property
    def nfev(self) -> int:
        return sum(len(p) for p in self.points)

    @property
    def all_points(self) -> np.ndarray:
        return np.concatenate(self.points)

    def inside(self) -> bool:
        P = self.all_points
        return bool(np.all(P >= self.lower) and np.all(P <= self.upper))


class CountedWithGradient(Counted):
    """The same, with the problem's analytic gradient."""

    def _gradient(self, X):
        self.grad_calls += len(X)
        return self.inner._gradient(X)

    def _value_and_gradient(self, X):
        self.points.append(X.copy())
        self.grad_calls += len(X)
        return self.inner._value_and_gradient(X)


def counted(spec: str, gradient: bool = True) -> Counted:
    return (CountedWithGradient if gradient else Counted)(spec)


def run(spec: str, problem: optframe.Problem, *, budget: int, seed: int = 0, x0=None, **kwargs) -> optframe.Result:
    return optframe.make_algorithm(spec).run(problem, x0=x0, seed=seed, stopping=Stopping(max_evals=budget), **kwargs)


# ----------------------------------------------------------------------------- registry
def test_every_peer_is_registered_under_its_documented_name():
    assert set(PEERS) == EXPECTED
    for family, prefix in ((scipy_plugins.FAMILY, "scipy"), (nlopt_plugins.FAMILY, "nlopt")):
        for key, cls in family.items():
            name = f"{prefix}:{key}"
            assert algorithms.get(name) is cls and cls().name == name  # the registry stamps the name it loads
            assert cls.registered_names == (name,)
            assert cls.summary() and cls.role in ("global", "local")
            assert cls.params_type.describe()  # every parameter documented for `optframe list`
    assert algorithms.get("scipy:lbfgsb").role == "local" and algorithms.get("nlopt:ln_bobyqa").role == "local"


# ----------------------------------------------------------------------------- optimum
# (spec, Hedar problem, budget, x0, atol): globals from nothing, locals from a point in the basin.
X0 = [-4.0, 6.5]
OPTIMUM = [
    ("scipy:de", "hedar:branin", 2000, None, 1e-6),
    ("scipy:dual_annealing(max_iter=50)", "hedar:branin", 2000, None, 1e-6),
    ("scipy:shgo", "hedar:branin", 2000, None, 1e-6),
    ("scipy:direct", "hedar:branin", 2000, None, 1e-6),
    ("scipy:basinhopping(max_iter=10)", "hedar:hump", 2000, None, 1e-6),
    ("scipy:lbfgsb", "hedar:booth", 500, X0, 1e-6),
    ("scipy:slsqp", "hedar:booth", 500, X0, 1e-6),
    ("scipy:powell", "hedar:booth", 500, X0, 1e-6),
    ("scipy:nelder_mead", "hedar:booth", 500, X0, 1e-6),
    ("scipy:trust_constr", "hedar:booth", 500, X0, 1e-6),
    ("nlopt:gn_mlsl_lds", "hedar:branin", 2000, None, 1e-6),
    ("nlopt:g_mlsl_lds", "hedar:hump", 2000, None, 1e-6),
    ("nlopt:gn_crs2_lm", "hedar:branin", 2000, None, 1e-6),
    ("nlopt:gn_direct_l", "hedar:branin", 2000, None, 1e-6),
    # The evolutionary peers converge slowly: they find the basin, not 1e-6.
    ("nlopt:gn_isres", "hedar:branin", 5000, None, 1e-4),
    ("nlopt:gn_esch", "hedar:branin", 5000, None, 1e-2),
    ("nlopt:gn_ags", "hedar:branin", 5000, None, 1e-2),
    ("nlopt:ld_lbfgs", "hedar:booth", 500, X0, 1e-6),
    ("nlopt:ld_slsqp", "hedar:booth", 500, X0, 1e-6),
    ("nlopt:ln_bobyqa", "hedar:booth", 500, X0, 1e-6),
    ("nlopt:ln_neldermead", "hedar:booth", 500, X0, 1e-6),
    ("nlopt:ln_sbplx", "hedar:booth", 500, X0, 1e-6),
]


def test_the_optimum_table_covers_every_peer():
    assert {spec.split("(")[0] for spec, *_ in OPTIMUM} >= set(PEERS)


@pytest.mark.parametrize("spec, problem, budget, x0, atol", OPTIMUM, ids=[o[0].split("(")[0] for o in OPTIMUM])
def test_reaches_the_optimum_of_a_2d_hedar_function(spec, problem, budget, x0, atol):
    if spec.split("(")[0] not in algorithms:
        pytest.skip(f"{spec} is not available in the installed NLopt")
    p = counted(problem)
    result = run(spec, p, budget=budget, seed=1, x0=x0, success_atol=atol)
    assert result.success, f"{spec}: f = {result.fun!r}, f* = {p.f_star!r} ({result.message})"
    distance = np.min(np.linalg.norm(p.x_star - result.x, axis=1))
    assert distance < (1e-2 if atol <= 1e-4 else 0.1), f"{spec} ended {distance} from the nearest minimiser"
    assert result.nfev == p.nfev <= budget and p.inside()


# ----------------------------------------------------------------------------- budget
@pytest.mark.parametrize("gradient", [True, False], ids=["analytic", "nograd"])
@pytest.mark.parametrize("name", PEERS)
def test_a_budget_of_50_stops_every_peer_at_50_or_fewer(name, gradient):
    p = counted("hedar:rosenbrock(n=2)", gradient)
    result = run(name, p, budget=50, seed=2)
    assert p.nfev <= 50, f"{name} evaluated {p.nfev} > 50 points"
    assert result.nfev == p.nfev and p.inside()
    assert result.stop_reason in STOP_REASONS
    if result.stop_reason == "budget":
        assert result.nfev == 50
    if gradient:
        assert result.njev == p.grad_calls


# ----------------------------------------------------------------------------- bounds
LOCALS = [n for n in PEERS if algorithms.get(n).role == "local"]


@pytest.mark.parametrize("corner", [[10.0, 10.0], [-10.0, 10.0]], ids=["upper", "mixed"])
@pytest.mark.parametrize("name", LOCALS + ["scipy:basinhopping(max_iter=5)", "scipy:dual_annealing(max_iter=5)"])
def test_starts_on_the_boundary_stay_inside_the_box(name, corner):
    # Nelder-Mead's first simplex, Powell's line searches and basin-hopping jumps leave the box
    # from a corner; the wrappers project those points, so the evaluator never rejects one.
    p = counted("hedar:booth")
    result = run(name, p, budget=300, seed=3, x0=corner)
    assert p.inside() and result.nfev == p.nfev <= 300 and np.isfinite(result.fun)


# ----------------------------------------------------------------------------- seeds
STOCHASTIC = [n for n in PEERS if algorithms.get(n).stochastic]


@pytest.mark.parametrize("name", STOCHASTIC)
def test_same_seed_identical_result(name):
    a, b = counted("hedar:branin"), counted("hedar:branin")
    ra = run(name, a, budget=200, seed=11)
    rb = run(name, b, budget=200, seed=11)
    assert (ra.fun, ra.nfev, ra.njev, ra.stop_reason) == (rb.fun, rb.nfev, rb.njev, rb.stop_reason)
    np.testing.assert_array_equal(ra.x, rb.x)
    np.testing.assert_array_equal(a.all_points, b.all_points)


@pytest.mark.parametrize("name", [n for n in STOCHASTIC if n.startswith("nlopt:")])
def test_nlopt_global_generator_is_reseeded_from_the_run(name):
    first, again = counted("hedar:branin"), counted("hedar:branin")
    run(name, first, budget=200, seed=5)
    run(name, counted("hedar:branin"), budget=137, seed=6)  # moves NLopt's global stream on
    nlopt.srand(12345)  # and so does anyone else's use of it
    run(name, again, budget=200, seed=5)
    np.testing.assert_array_equal(first.all_points, again.all_points)
    other = counted("hedar:branin")
    run(name, other, budget=200, seed=7)
    n = min(len(other.all_points), len(first.all_points))
    assert not np.array_equal(other.all_points[:n], first.all_points[:n])


# ----------------------------------------------------------------------------- gradients
@pytest.mark.parametrize("name", GRADIENT_BASED + ["nlopt:g_mlsl_lds", "scipy:de(max_iter=3)"])
def test_analytic_gradients_are_passed_and_counted(name):
    p = counted("hedar:booth", gradient=True)
    result = run(name, p, budget=400, seed=4, x0=X0)
    assert result.njev == p.grad_calls > 0
    assert result.nfev == p.nfev
    if name in ("scipy:lbfgsb", "nlopt:ld_lbfgs"):
        assert result.nfev == result.njev  # one fused value-and-gradient call per point, no differences


@pytest.mark.parametrize("name", GRADIENT_BASED)
def test_without_a_gradient_the_differences_are_counted(name):
    scipy_fd = counted("hedar:booth", gradient=False)
    result = run(name, scipy_fd, budget=400, x0=X0)
    assert result.nfev == scipy_fd.nfev and result.success
    if name.startswith("scipy:"):
        assert result.njev == 0  # scipy's own differences are plain counted evaluations
        ours = counted("hedar:booth", gradient=False)
        result = run(f"{name}(fd='evaluator')", ours, budget=400, x0=X0)
        assert result.njev > 0 and result.nfev == ours.nfev and result.success
    else:
        assert result.njev > 0  # NLopt's LD_* ask the evaluator, which differences at 2n evaluations


# ----------------------------------------------------------------------------- accounting
def test_de_evaluates_whole_generations_as_batches():
    p = counted("hedar:branin")
    run("scipy:de(max_iter=3, polish=False)", p, budget=1000)
    assert {len(b) for b in p.points} == {30}  # popsize 15 * n 2, one batch per generation
    q = counted("hedar:branin")
    run("scipy:de(max_iter=3, polish=False, vectorized=False, updating='immediate')", q, budget=1000)
    assert {len(b) for b in q.points} == {1}


def test_nlopt_objective_stops_asking_the_evaluator_once_a_stop_is_pending():
    class FakeOpt:
        stops = 0

        def force_stop(self):
            self.stops += 1

    ev = Evaluator(counted("hedar:booth"), max_evals=3)
    opt = FakeOpt()
    objective = nlopt_plugins._Objective(ev, opt)
    grad = np.empty(2)
    values = [objective(np.array([0.5, 0.5]), grad) for _ in range(6)]
    assert ev.nfev == 3 and ev.problem.nfev == 3  # 3 counted, the rest answered without evaluating
    assert isinstance(objective.pending, BudgetExhausted) and opt.stops == 1
    assert all(math.isfinite(v) for v in values) and np.all(grad == 0.0)


@pytest.mark.parametrize(
    "name", ["scipy:de", "scipy:lbfgsb", "scipy:direct", "nlopt:gn_crs2_lm", "nlopt:ln_bobyqa", "nlopt:ld_lbfgs"]
)
def test_errors_in_the_objective_get_out_of_the_peer(name):
    calls = []

    def fragile(x):
        calls.append(x)
        if len(calls) == 5:
            raise ValueError("boom")
        return float(np.sum(x**2))

    with pytest.raises(ObjectiveError, match="boom"):
        optframe.minimize(fragile, [(-1, 1), (-1, 1)], method=name, seed=0, max_evals=100, x0=[0.5, 0.5])


def test_success_is_the_frameworks_verdict_not_the_peers():
    # shgo's defaults stop at the saddle point of the six-hump camel and call it a success.
    p = counted("hedar:hump")
    result = run("scipy:shgo", p, budget=1000)
    assert "successfully" in result.message
    assert not result.success and result.fun - p.f_star > 0.5


STOPS = [
    ("scipy:de(max_iter=2)", "max_iter"),
    ("scipy:dual_annealing(max_iter=3)", "max_iter"),
    ("scipy:direct(max_iter=3)", "max_iter"),
    ("scipy:basinhopping(max_iter=3)", "max_iter"),
    ("scipy:basinhopping(max_iter=50, niter_success=2)", "stalled"),
    ("scipy:lbfgsb(max_iter=2)", "max_iter"),
    ("scipy:lbfgsb", "gtol"),
    ("scipy:slsqp(max_iter=2)", "max_iter"),
    ("scipy:nelder_mead(max_iter=5)", "max_iter"),
    ("scipy:trust_constr(max_iter=3)", "max_iter"),
    ("nlopt:ln_bobyqa(maxeval=10)", "budget"),
    ("nlopt:gn_crs2_lm(maxeval=100)", "budget"),
    ("nlopt:ln_bobyqa", "xtol"),
]


@pytest.mark.parametrize("spec, reason", STOPS, ids=[s for s, _ in STOPS])
def test_the_peers_own_stops_map_onto_optframe_reasons(spec, reason):
    p = counted("hedar:rosenbrock(n=2)")
    result = run(spec, p, budget=5000, seed=8, x0=[-1.2, 1.0])
    assert result.stop_reason == reason, result.message
    if spec == "nlopt:ln_bobyqa(maxeval=10)":
        assert result.nfev == 10


def test_run_max_iter_caps_the_peers_iterations():
    result = run("scipy:de", counted("hedar:branin"), budget=5000)
    capped = optframe.make_algorithm("scipy:de").run(
        counted("hedar:branin"), seed=0, stopping=Stopping(max_evals=5000, max_iter=3)
    )
    assert capped.stop_reason == "max_iter" and capped.nfev < result.nfev


# ----------------------------------------------------------------------------- composition
def test_local_peers_refine_a_global_stages_population():
    p = counted("hedar:hump")
    result = run("scipy:de(max_iter=5, polish=False)>scipy:lbfgsb(top=4)", p, budget=3000)
    assert result.success and result.population.shape == (4, 2)
    assert result.stages[0].population is not None  # DE hands its final population over
    assert result.nfev == p.nfev


def test_de_starts_from_the_handed_over_points():
    # A single best point (random search hands over no population), topped up to popsize * n.
    p = counted("hedar:branin")
    run("random_search(max_iter=1, batch=20)>scipy:de(max_iter=2, polish=False)", p, budget=3000)
    best = p.points[0][np.argmin(p.inner._evaluate(p.points[0]))]
    assert len(p.points[1]) == 30 and np.isclose(p.points[1], best, rtol=0, atol=1e-12).all(axis=1).any()
    # A whole population: DE's final generation seeds the next DE.
    q = counted("hedar:branin")
    result = run("scipy:de(max_iter=2, polish=False)>scipy:de(max_iter=2, polish=False)", q, budget=3000)
    handed = np.sort(result.stages[0].population, axis=0)
    first_generation = q.points[3]  # stage 1: initial population + 2 generations = batches 0, 1, 2
    np.testing.assert_allclose(np.sort(first_generation, axis=0), handed, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- parameters
@pytest.mark.parametrize(
    "spec",
    [
        "scipy:de(updating='immediate')",
        "scipy:de(mutation_low=1.5)",
        "nlopt:g_mlsl_lds(local='ln_praxis')",
        "scipy:lbfgsb(fd='cs')",
    ],
)
def test_bad_parameters_fail_at_construction(spec):
    with pytest.raises(ParameterError):
        optframe.make_algorithm(spec)


@pytest.mark.parametrize("name", ["nlopt:gn_crs2_lm", "scipy:dual_annealing(max_iter=None)"])
def test_a_peer_that_would_never_stop_is_refused(name):
    with pytest.raises(ParameterError, match="never stops"):
        optframe.make_algorithm(name).run(counted("hedar:branin"), seed=0, stopping=Stopping())
