"""Budget- and dimension-aware sizing of global stages (m="auto", max_iter="auto")."""

from __future__ import annotations

import math

import pytest

import optframe
from optframe import Stopping
from optframe.errors import ParameterError
from optframe.sizing import iterations, population


def test_population_is_cmas_default_with_the_papers_floor():
    assert [population(n) for n in (1, 2, 10, 17, 30, 100)] == [10, 10, 10, 12, 14, 17]
    assert population(30) == 4 + math.floor(3 * math.log(30))


def test_iterations_are_25n_capped_by_the_budget_share():
    assert iterations(4, 10, math.inf) == 100
    assert iterations(10, 10, 10_000) == 250  # (2500 - 10) // 9 = 276 > 250
    assert iterations(10, 10, 2_000) == (500 - 10) // 9
    assert iterations(10, 10, 20) == 1


def run_em(spec, problem, budget):
    r = optframe.make_algorithm(spec).run(optframe.make_problem(problem), seed=0, stopping=Stopping(max_evals=budget))
    return r.stages[0] if r.stages else r


@pytest.mark.parametrize("budget", [2_000, 10_000, 100_000])
def test_auto_em_spends_at_most_its_share(budget):
    s = run_em("em(m='auto', max_iter='auto')>bfgs", "hedar:rastrigin(n=10)", budget)
    assert s.nfev <= 0.25 * budget and s.nfev == 10 + 9 * iterations(10, 10, budget)


def test_auto_em_grows_with_n_and_share_is_a_parameter():
    s = run_em("em(m=auto, max_iter=auto, share=0.5)", "hedar:rastrigin(n=30)", 2_000)
    assert s.message.endswith("of 14 points") and s.nfev <= 1_000


def test_explicit_parameters_and_the_paper_alias_are_untouched():
    chain = optframe.make_algorithm("em-mdfp")
    em = chain.stages[0]
    assert (em.params.m, em.params.max_iter) == (10, 30) and chain.spec == "em>mdfp"
    s = run_em("em-mdfp", "hedar:booth", 10_000)
    assert s.nfev == 280  # the paper's 10 + 9 * 30, whatever the budget
    with pytest.raises(ParameterError, match="m"):
        optframe.make_algorithm("em(m='big')")
