"""CMA-ES from pycma (``cma``, ``cma:ipop``, ``cma:bipop``) under optframe's evaluator.

The conformance suite runs all three on a 3-D sphere; these tests add what is specific to the
wrapper: the budget is exact (counted independently of the evaluator), the box is never left
even with the optimum in a corner, the run's generator alone fixes the run (numpy's global one
does not matter), the IPOP/BIPOP population schedules, starts and hand-over in a chain, the
optional-extra error, and that it solves Rastrigin(5) and Rosenbrock(5) at a modest budget.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import optframe
from optframe import Stopping
from optframe.extras import MissingExtraError

from support import Recorder, check_budget_exact_and_box_never_left, corner_problem, corner_sphere

pytest.importorskip("cma")

SPECS = ["cma", "cma:ipop", "cma:bipop"]


def _run(spec, problem, seed=1, budget=2000, x0=None, **stop):
    return optframe.make_algorithm(spec).run(problem, x0=x0, seed=seed, stopping=Stopping(max_evals=budget, **stop))


@pytest.mark.parametrize("spec", SPECS)
@pytest.mark.parametrize("budget", [1, 13, 500, 3001])
def test_budget_exact_and_box_never_left(spec, budget):
    check_budget_exact_and_box_never_left(spec, budget, restarted=spec != "cma")


def test_same_seed_same_run_whatever_numpys_global_generator():
    runs = []
    for global_seed in (0, 123):
        np.random.seed(global_seed)
        rec = Recorder(corner_sphere)
        result = _run("cma:bipop", corner_problem(rec), seed=7, budget=3000)
        runs.append((rec.all_points, result.fun, result.nfev))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1:] == runs[1][1:]
    rec = Recorder(corner_sphere)
    _run("cma:bipop", corner_problem(rec), seed=8, budget=3000)
    assert not np.array_equal(rec.all_points[:50], runs[0][0][:50])


def _batch_sizes(spec, budget=20000):
    rastrigin = optframe.make_problem("hedar:rastrigin(n=3)")  # built once, not once a batch
    rec = Recorder(rastrigin.evaluate)
    problem = optframe.FunctionProblem(rec.fun, [(-5.12, 5.12)] * 3, vectorized=True, name="r3")
    _run(spec, problem, seed=3, budget=budget)
    return [len(p) for p in rec.points]


def test_ipop_doubles_the_population_and_bipop_interleaves_small_runs():
    ipop = _batch_sizes("cma:ipop")
    lam = 4 + int(3 * np.log(3))  # pycma's default population for n = 3
    distinct = list(dict.fromkeys(ipop))
    assert distinct[:4] == [lam, 2 * lam, 4 * lam, 8 * lam]
    bipop = _batch_sizes("cma:bipop")
    large = [s for s in dict.fromkeys(bipop) if s in (lam, 2 * lam, 4 * lam, 8 * lam)]
    assert large[:3] == [lam, 2 * lam, 4 * lam]
    # after a large run, BIPOP's small regime runs with lam <= popsize < the last large popsize
    after_first_large = bipop[bipop.index(2 * lam) :]
    assert any(s < 2 * lam for s in after_first_large)


def test_restarts_zero_is_one_run_ending_by_pycmas_own_rule():
    rec = Recorder(corner_sphere)
    result = _run("cma", corner_problem(rec), budget=100000)
    assert result.nfev < 100000 and result.stop_reason in ("ftol", "xtol", "stalled", "converged")
    assert result.fun < 1e-8


def test_starts_from_the_given_point():
    rec = Recorder(corner_sphere)
    x0 = np.array([-0.5, 0.25, 0.0])
    _run("cma(sigma0=1e-4)", corner_problem(rec), x0=x0, budget=7)
    assert np.abs(rec.all_points - x0).max() < 0.01  # the first generation is around x0


def test_starts_from_a_populations_best_point():
    from optframe.algorithm import Start
    from optframe.algorithms.peers.cma_es import CMA
    from optframe.evaluator import Evaluator

    rec = Recorder(corner_sphere)
    population = np.array([[-0.9, -0.9, -0.9], [0.5, 0.5, 0.5], [-0.1, 0.2, 0.3]])
    ev = Evaluator(corner_problem(rec), max_evals=7)
    start = Start(population, corner_sphere(population))  # values known: [0.5]*3 is the best
    with pytest.raises(optframe.errors.BudgetExhausted):
        CMA(sigma0=1e-4).run(ev, start, np.random.default_rng(0), Stopping())
    assert rec.nfev == 7 and np.abs(rec.all_points - population[1]).max() < 0.01


def test_hands_its_best_on_in_a_chain():
    problem = optframe.make_problem("hedar:rosenbrock(n=5)")
    result = _run("cma(tolfun=1e-3)>bfgs", problem, budget=20000)
    cma_stage, bfgs_stage = result.stages
    assert cma_stage.stop_reason == "ftol" and bfgs_stage.nfev > 0
    assert bfgs_stage.fun <= cma_stage.fun and result.fun < 1e-8


@pytest.mark.parametrize(
    "spec, problem, budget",
    [
        ("cma:ipop", "hedar:rastrigin(n=5)", 20000),
        ("cma:bipop", "hedar:rastrigin(n=3)", 20000),  # half its budget goes to small runs
        pytest.param("cma:bipop", "hedar:rastrigin(n=5)", 50000, marks=pytest.mark.slow),
        ("cma", "hedar:rosenbrock(n=5)", 5000),
    ],
)
def test_solves_at_a_modest_budget(spec, problem, budget):
    p = optframe.make_problem(problem)
    solved = [_run(spec, p, seed=s, budget=budget, target=p.f_star + 1e-8).success for s in range(3)]
    assert sum(solved) >= 2, (spec, problem, solved)


def test_missing_pycma_names_the_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)  # what Python does for a module it cannot import
    with pytest.raises(MissingExtraError, match=r'pip install "optframe\[cma\]"'):
        _run("cma", optframe.make_problem("hedar:sphere(n=2)"), budget=10)


def test_bad_parameters_name_the_value():
    with pytest.raises(optframe.errors.ParameterError, match="sigma0"):
        optframe.make_algorithm("cma(sigma0=0)")
    with pytest.raises(optframe.errors.ParameterError, match="popsize"):
        optframe.make_algorithm("cma:bipop(popsize=1)")
