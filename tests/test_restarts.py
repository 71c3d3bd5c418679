"""Restarts in the chain language (``*``), per-stage budgets and basin memory."""

from __future__ import annotations

import math

import numpy as np
import pytest

import optframe
from optframe import Stopping
from optframe.algorithm import Algorithm, Outcome
from optframe.basins import BasinMemory, critical_distance
from optframe.errors import ParameterError, SpecError
from optframe.params import Params, param
from optframe.registry import algorithms
from optframe.restart import Restart
from optframe.spec import RepeatSpec, StageSpec, parse_chain

from support import make_sphere

RASTRIGIN = "hedar:rastrigin(n=5)"


def run(spec, problem=RASTRIGIN, seed=1, **stopping):
    p = optframe.make_problem(problem) if isinstance(problem, str) else problem
    return optframe.make_algorithm(spec).run(p, seed=seed, stopping=Stopping(**(stopping or {"max_evals": 3000})))


# ----------------------------------------------------------------- grammar
@pytest.mark.parametrize(
    "spec", ["(em>bfgs)*", "cma*(grow=2)>bfgs", "((em(m=3)>bfgs(top=2))*(restarts=3)>lm)*", "em>bfgs*", "(em>bfgs)"]
)
def test_grammar_round_trips(spec):
    items = parse_chain(spec)
    again = parse_chain(">".join(map(str, items)))
    assert again == items


def test_grammar_structure():
    (rep, local) = parse_chain("(em(m=20)>bfgs)*(grow=2, restarts=4)>lm")
    assert isinstance(rep, RepeatSpec) and rep.options == {"grow": 2, "restarts": 4}
    assert rep.body == [StageSpec("em", {"m": 20}), StageSpec("bfgs")] and local == StageSpec("lm")
    assert parse_chain("(em>bfgs)") == [StageSpec("em"), StageSpec("bfgs")]  # parentheses alone only group


@pytest.mark.parametrize(
    "spec, match",
    [
        ("em**", "more than one"),
        ("em*x", "must be followed"),
        ("(em>bfgs", "unbalanced"),
        ("em*(restarts=0)", "restarts"),
        ("em*(grow=2, grow_param='zz')", "zz"),
        ("bfgs*(grow=2)", "population"),
        ("em*(nope=1)", "nope"),
    ],
)
def test_grammar_errors_are_one_line(spec, match):
    with pytest.raises((SpecError, ParameterError), match=match):
        optframe.make_algorithm(spec)


def test_spec_of_a_built_restart_rebuilds_it():
    chain = optframe.make_algorithm("(em(m=12, max_iter=5)>bfgs(top=2, memory=True))*(grow=2, budget=400)>ccd")
    assert chain.spec == "(em(m=12, max_iter=5)>bfgs(top=2, memory=True))*(grow=2.0, budget=400)>ccd"
    assert optframe.make_algorithm(chain.spec).spec == chain.spec


# ----------------------------------------------------------------- behaviour
def test_restarts_spend_the_whole_budget_and_every_restart_is_a_stage():
    once = run("em>bfgs")
    again = run("(em>bfgs)*")
    assert once.nfev < 400 and again.nfev == 3000 and again.stop_reason == "budget"
    assert len(again.stages) > 10 and all(
        s.message.startswith(f"restart {i // 2 + 1}:") for i, s in enumerate(again.stages)
    )
    assert sum(s.nfev for s in again.stages) == again.nfev
    assert again.fun <= once.fun
    # each restart's trace slice lies in its own evaluation range
    counts = np.cumsum([0] + [s.nfev for s in again.stages])
    for s, lo, hi in zip(again.stages, counts[:-1], counts[1:], strict=True):
        assert np.all((s.trace[:, 0] > lo) & (s.trace[:, 0] <= hi))


def test_restarts_are_reproducible_and_use_fresh_streams():
    (pa, rec_a), (pb, rec_b) = make_sphere(), make_sphere()
    a, b = run("(em(max_iter=5)>bfgs)*", problem=pa, seed=4), run("(em(max_iter=5)>bfgs)*", problem=pb, seed=4)
    assert a.fun == b.fun and [s.nfev for s in a.stages] == [s.nfev for s in b.stages]
    np.testing.assert_array_equal(rec_a.all_points, rec_b.all_points)
    counts = np.cumsum([0] + [s.nfev for s in a.stages])[:-1:2]  # where each restart's EM begins
    firsts = rec_a.all_points[counts]
    assert len({tuple(x) for x in firsts}) == len(firsts) > 5  # every restart draws its own population


def test_ipop_growth_doubles_the_population():
    r = run("em(m=4, max_iter=3)*(grow=2, restarts=4)", max_evals=10_000)
    assert [s.method for s in r.stages] == [
        "em(m=4, max_iter=3)",
        "em(m=8, max_iter=3)",
        "em(m=16, max_iter=3)",
        "em(m=32, max_iter=3)",
    ]
    assert [s.nfev for s in r.stages] == [4 + 3 * 3, 8 + 7 * 3, 16 + 15 * 3, 32 + 31 * 3]


def test_budget_per_restart_is_exact_and_grows():
    problem, rec = make_sphere()
    r = run("em*(restarts=3, budget=100, grow_budget=1.5)>bfgs(budget=7)", problem=problem, max_evals=5000)
    assert [s.nfev for s in r.stages[:3]] == [100, 150, 225] and r.stages[3].nfev <= 7
    assert r.nfev == rec.nfev and np.all(np.abs(rec.all_points) <= 1)


def test_target_and_run_budget_end_the_restarts():
    problem, rec = make_sphere()
    r = run("(em(max_iter=3)>bfgs)*", problem=problem, max_evals=5000, target=1e-8)
    assert r.stop_reason == "target" and r.fun <= 1e-8 and r.nfev == rec.nfev < 5000
    r = run("(em>bfgs)*", max_evals=333)
    assert r.nfev == 333 and r.stop_reason == "budget"


def test_callback_sees_the_restart_number():
    seen = set()
    p = optframe.make_problem(RASTRIGIN)
    optframe.make_algorithm("(em(max_iter=2)>bfgs)*(restarts=3)").run(
        p, seed=0, stopping=Stopping(max_evals=2000), callback=lambda info: seen.add(info.stage)
    )
    assert {"em#1", "em#2", "em#3", "bfgs#1"} <= seen


def test_local_restarts_start_at_uniform_points():
    r = run("bfgs*(restarts=4)")
    starts = {tuple(np.round(s.x, 6)) for s in r.stages}
    assert len(r.stages) == 4 and len(starts) > 1


def test_nested_restarts_and_start_best():
    r = run("((em(max_iter=3)>bfgs)*(restarts=2)>ccd(max_iter=2))*(restarts=2)")
    assert [s.method for s in r.stages] == ["em(max_iter=3)", "bfgs", "em(max_iter=3)", "bfgs", "ccd(max_iter=2)"] * 2
    r = run("(em(m=4, max_iter=2)>bfgs)*(restarts=3, start='best')")
    assert r.stages[2].fun <= r.stages[1].fun  # restart 2 starts at the best point so far


def test_a_third_party_stage_restarts_and_grows():
    @__import__("dataclasses").dataclass(frozen=True)
    class P(Params):
        size: int = param(3, "points per call", low=1)

    class Sampler(Algorithm[P]):
        name = "test_sampler"
        population_param = "size"

        def run(self, evaluator, start, rng, stopping):
            X = evaluator.lower + rng.random((self.params.size, evaluator.n)) * (evaluator.upper - evaluator.lower)
            evaluator.batch(X)
            return Outcome("max_iter", f"{self.params.size} points")

    algorithms.add("test_sampler", Sampler)
    try:
        r = run("test_sampler*(grow=3, restarts=3)>bfgs", max_evals=500)
        assert [s.nfev for s in r.stages[:3]] == [3, 9, 27] and r.stages[3].method == "bfgs"
    finally:
        algorithms.remove("test_sampler")


def test_restart_is_a_plain_algorithm_too():
    problem, rec = make_sphere()
    chain = optframe.make_algorithm("(em(max_iter=3)>bfgs)*")
    restart = chain.stages[0]
    assert isinstance(restart, Restart) and restart.role == "global"
    ev = optframe.Evaluator(problem, max_evals=400)
    with pytest.raises(optframe.errors.BudgetExhausted):
        restart.run(ev, optframe.algorithm.Start(), np.random.default_rng(0), Stopping(max_evals=400))
    assert ev.nfev == 400 == rec.nfev


# ----------------------------------------------------------------- basin memory
def test_critical_distance_is_rinnooy_kan_timmers_rule():
    # r_k = pi^-1/2 (Gamma(1 + n/2) sigma ln k / k)^(1/n) in the unit cube
    for n, k, sigma in [(2, 1000, 2.0), (5, 500, 4.0), (10, 10_000, 2.0)]:
        expected = (math.gamma(1 + n / 2) * sigma * math.log(k) / k) ** (1 / n) / math.sqrt(math.pi)
        assert critical_distance(n, k, sigma) == pytest.approx(expected, rel=1e-12)
    assert critical_distance(3, 1) == math.inf
    assert critical_distance(2, 10_000) < critical_distance(2, 100)


def test_basin_memory_scales_the_box():
    mem = BasinMemory(np.array([0.0, -100.0]), np.array([1.0, 100.0]), sigma=2.0)
    mem.add(np.array([0.5, 0.0]))
    r = mem.radius(1000)
    assert not mem.is_new(np.array([0.5 + 0.5 * r, 0.0]), 1000)
    assert mem.is_new(np.array([0.5, 200 * 1.5 * r]), 1000)
    assert mem.is_new(np.array([0.5 + 1.5 * r, 0.0]), 1000)
    with pytest.raises(ValueError, match="sigma"):
        BasinMemory(np.zeros(2), np.ones(2), sigma=0)


def test_basin_memory_lets_better_starts_through():
    """MLSL's single-linkage test: a start better than every remembered point near it is new."""
    mem = BasinMemory(np.zeros(2), np.ones(2))
    mem.add(np.array([0.5, 0.5]), 3.0)
    near = np.array([0.5 + 0.5 * mem.radius(100), 0.5])
    assert not mem.is_new(near, 100, 4.0) and not mem.is_new(near, 100)  # worse, or unknown: blocked
    assert mem.is_new(near, 100, 2.0)


def test_memory_skips_starts_near_known_basins():
    """On a convex function every local search ends at the same point: with memory, a start
    next to that point is not searched again, and the restart loop ends once nothing is new."""
    problem, rec = make_sphere()
    x_star = np.array([0.3, -0.2, 0.1])
    chain = optframe.make_algorithm("bfgs(memory=True)*(start='best')")
    r = chain.run(problem, x0=x_star + 0.3, seed=0, stopping=Stopping(max_evals=2000))
    assert r.stages[-1].message.endswith("(basin memory)") and r.nfev < 2000
    plain = optframe.make_algorithm("bfgs*(start='best')").run(
        problem, x0=x_star + 0.3, seed=0, stopping=Stopping(max_evals=2000)
    )
    assert plain.nfev == 2000


def test_memory_with_top_k_refines_only_new_basins():
    r_mem = run("(em(max_iter=10)>bfgs(top=5, memory=True))*(restarts=4)", problem="hedar:hump", max_evals=5000)
    r_all = run("(em(max_iter=10)>bfgs(top=5))*(restarts=4)", problem="hedar:hump", max_evals=5000)
    local_mem = sum(s.nfev for s in r_mem.stages[1::2])
    local_all = sum(s.nfev for s in r_all.stages[1::2])
    assert local_mem < local_all and r_mem.success


@pytest.mark.parametrize(
    "spec",
    [
        "(em(max_iter=5)>bfgs(top=3, memory=True))*",
        "bfgs(memory=4)*(grow_budget=2, budget=30)",
        "em*(grow=2)>ccd(budget=50)",
    ],
)
def test_composites_obey_the_conformance_rules(spec):
    for budget in (7, 300):
        problem, rec = make_sphere(with_gradient=False)
        a = optframe.make_algorithm(spec).run(problem, seed=5, stopping=Stopping(max_evals=budget))
        assert a.nfev == rec.nfev <= budget and np.all(np.abs(rec.all_points) <= 1)
        b = optframe.make_algorithm(spec).run(make_sphere(False)[0], seed=5, stopping=Stopping(max_evals=budget))
        assert (a.fun, a.nfev) == (b.fun, b.nfev)


def test_grow_finds_a_conventional_population_name():
    pytest.importorskip("cma")
    # pycma's population is 'popsize', left at None: the restart starts from its 4 + floor(3 ln n) = 7
    r = run("(cma(max_iter=3)>bfgs(budget=20))*(grow=2, restarts=3)", problem="hedar:rastrigin(n=3)", max_evals=5000)
    assert [s.method for s in r.stages[::2]] == [
        "cma(max_iter=3)",
        "cma(popsize=14, max_iter=3)",
        "cma(popsize=28, max_iter=3)",
    ]
