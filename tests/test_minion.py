"""minionpy's CEC-winning optimisers as stages (algorithms/peers/minion_plugins.py): each solves a
sphere, the budget is exact and the box never left (counted independently), the evaluator's
stop signals cross minion's C++ with their true reason, starts join minion's first population,
and a run without a budget is refused naming the fix. The conformance kit runs on every name in
tests/test_conformance.py.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import optframe
from optframe.errors import ParameterError
from optframe.extras import MissingExtraError

pytest.importorskip("minionpy")

from optframe.algorithms.peers.minion_plugins import FAMILY  # noqa: E402

from support import Recorder, check_budget_exact_and_box_never_left, corner_sphere, make_sphere  # noqa: E402

NAMES = [f"minion:{key}" for key in FAMILY]


@pytest.mark.parametrize("name", NAMES)
def test_solves_a_sphere(name):
    problem, _ = make_sphere(False)
    res = optframe.minimize(problem, method=name, seed=3, max_evals=20_000, target=1e-8)
    assert res.stop_reason == "target" and res.fun <= 1e-8, (res.stop_reason, res.fun)


@pytest.mark.parametrize("name", ["minion:jso", "minion:lsrtde", "minion:j2020", "minion:bipop_acmaes"])
def test_budget_exact_and_box_never_left(name):
    # minion plans with the budget and may ask for a few points past it: the evaluator cuts them
    check_budget_exact_and_box_never_left(name, 1_001, restarted=False)


def test_a_callback_stop_crosses_minion_with_its_reason():
    problem, rec = make_sphere(False)
    res = optframe.minimize(problem, method="minion:jso", seed=1, max_evals=5_000, callback=lambda info: info.nit >= 4)
    assert res.stop_reason == "callback" and res.nit == 4 and rec.nfev == res.nfev


def test_a_seeded_run_is_reproducible_and_the_seed_matters():
    runs = [
        optframe.minimize("hedar:rastrigin(n=4)", method="minion:lsrtde", seed=s, max_evals=2_000) for s in (5, 5, 6)
    ]
    np.testing.assert_array_equal(runs[0].x, runs[1].x)
    assert runs[0].fun == runs[1].fun and not np.array_equal(runs[0].x, runs[2].x)


def test_the_handed_over_start_joins_the_first_population():
    rec = Recorder(corner_sphere)
    problem = optframe.FunctionProblem(rec.fun, [(-1.0, 1.0)] * 3, vectorized=True, name="corner")
    x0 = np.array([0.25, -0.5, 0.75])
    optframe.minimize(problem, method="minion:jso(population_size=12)", x0=x0, seed=2, max_evals=200)
    first = rec.points[0]
    assert len(first) == 12 and np.any(np.all(np.isclose(first, x0), axis=1))


def test_without_a_budget_the_stage_says_how_to_give_one():
    problem, _ = make_sphere(False)
    with pytest.raises(ParameterError, match=r"give the run a budget \(max_evals\).*minion:jso\(max_evals=N\)"):
        optframe.minimize(problem, method="minion:jso", seed=1, max_evals=None, max_iter=10)
    res = optframe.minimize(problem, method="minion:jso(max_evals=300)", seed=1, max_evals=None)
    assert res.nfev <= 300


def test_bad_parameters_name_the_value():
    with pytest.raises(ParameterError, match="population_size"):
        optframe.make_algorithm("minion:arrde(population_size=2)")


def test_missing_minionpy_names_the_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "minionpy", None)  # what Python does for a module it cannot import
    problem, _ = make_sphere(False)
    with pytest.raises(MissingExtraError, match=r'pip install "optframe\[minion\]"'):
        optframe.minimize(problem, method="minion:jso", seed=1, max_evals=100)
