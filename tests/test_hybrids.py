"""Hybrids: the registered EM-MDFP aliases, global>local compositions by spec, top=k, and the
acceptance runs of em>bfgs on the paper's Table 3 functions."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.registry import Alias, algorithms

from support import make_sphere

#: Table 3's functions with the paper's EM iterations.
TABLE3 = [
    ("hedar:beale", 30),
    ("hedar:hump", 30),
    ("hedar:matyas", 30),
    ("hedar:sum_squares(n=5)", 30),
    ("hedar:zakharov(n=2)", 30),
    ("hedar:levy(n=2)", 30),
    ("hedar:trid(n=6)", 100),
    ("hedar:michalewicz(n=2)", 30),
    ("hedar:michalewicz(n=5)", 100),
]


def test_em_mdfp_is_the_papers_protocol():
    alias = algorithms.get("em-mdfp")
    assert isinstance(alias, Alias) and alias.spec == "em(m=10, max_iter=30)>mdfp"
    chain = optframe.make_algorithm("em-mdfp")
    em, mdfp = chain.stages
    assert (em.name, em.params.m, em.params.max_iter) == ("em", 10, 30)
    assert (mdfp.name, mdfp.params.step, mdfp.params.gtol) == ("mdfp", None, 1e-6)


def test_em_mdfp_solves_booth():
    r = optframe.make_algorithm("em-mdfp").run(optframe.make_problem("hedar:booth"), seed=0)
    assert r.fun < 1e-10 and r.stages[0].nfev == 280 and r.stages[1].stop_reason == "gtol"


def test_em_mdfp_ik_hands_over_at_the_em_target():
    chain = optframe.make_algorithm("em-mdfp-ik")
    assert chain.stages[0].params.target == 0.1 and chain.stages[0].params.max_iter is None
    problem, _ = make_sphere()
    r = chain.run(problem, seed=1)
    em_stage, mdfp_stage = r.stages
    assert em_stage.stop_reason == "target" and em_stage.fun <= 0.1 and em_stage.nit < 25 * 3
    assert mdfp_stage.nfev > 0 and r.fun < 1e-10


@pytest.mark.parametrize(
    "spec",
    [
        "em>bfgs",
        "em>dfp",
        "em>ccd",
        "em>mdfp(step=0.5)",
        "random_search(max_iter=3)>bfgs",
        "em(m=5, max_iter=5)>bfgs>ccd",
    ],
)
def test_any_global_stage_composes_with_any_local_stage(spec):
    problem, rec = make_sphere()
    r = optframe.make_algorithm(spec).run(problem, seed=0, stopping=optframe.Stopping(max_evals=5000))
    assert len(r.stages) == spec.count(">") + 1
    assert r.success and r.nfev == rec.nfev
    assert np.all(rec.all_points >= -1) and np.all(rec.all_points <= 1)


def test_local_stage_starts_at_the_global_stages_best_point():
    problem, rec = make_sphere()
    r = optframe.make_algorithm("em(m=6, max_iter=4)>bfgs").run(problem, seed=3)
    em_nfev = r.stages[0].nfev
    first_local = rec.all_points[em_nfev]
    np.testing.assert_array_equal(first_local, r.stages[0].x)


def test_top_k_refines_several_points_of_the_population():
    problem = optframe.make_problem("hedar:hump")
    r = optframe.make_algorithm("em(m=10, max_iter=10)>bfgs(top=4)").run(problem, seed=2)
    local = r.stages[1]
    assert local.population.shape == (4, 2)
    assert r.success


# ----------------------------------------------------------------- acceptance: em>bfgs
@pytest.mark.parametrize("name, iterations", [c for c in TABLE3 if c[0] != "hedar:michalewicz(n=5)"])
def test_em_bfgs_solves_table3_functions_in_29_of_30_seeds(name, iterations):
    problem = optframe.make_problem(name)
    chain = optframe.make_algorithm(f"em(m=10, max_iter={iterations})>bfgs")
    wins = sum(chain.run(problem, seed=seed).success for seed in range(30))
    assert wins >= 29, f"{name}: em>bfgs succeeded in {wins}/30 seeds"


def test_em_mdfp_table3_protocol_runs_on_every_function():
    """A smoke test of the study's protocol (the full protocol is the study studies/paper/table3.toml)."""
    for name, iterations in TABLE3:
        lam = {"hedar:michalewicz(n=2)": "(step=0.05)", "hedar:michalewicz(n=5)": "(step=0.008)"}.get(name, "")
        chain = optframe.make_algorithm(f"em(m=10, max_iter={iterations})>mdfp{lam}")
        r = chain.run(optframe.make_problem(name), seed=0)
        assert r.stages[0].nfev == 10 + 9 * iterations
        assert r.stages[1].stop_reason in ("gtol", "max_iter", "stalled")
        assert r.fun <= r.stages[0].fun
