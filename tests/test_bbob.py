"""The ``bbob:`` problem family: COCO's numbers, unchanged, behind optframe's Problem.

Values are compared with an independent path through cocoex (its ``Suite`` problems, one point
per call) at random points for all 24 functions; f(x_opt) = f_opt; the published check value
92.30397568 (f1, instance 1, n = 5, x = 0); names and aliases; bad input; the missing extra.
"""

from __future__ import annotations

import pickle
import sys

import numpy as np
import pytest

import optframe
from optframe.errors import ParameterError, UnknownNameError
from optframe.extras import MissingExtraError

cocoex = pytest.importorskip("cocoex")

from optframe.problems.bbob import GROUPS, NAMES, BBOBProblem  # noqa: E402


@pytest.fixture(scope="module")
def suite():
    s = cocoex.Suite("bbob", "", "dimensions:2,5,10 instance_indices:1,3")
    yield s
    s.free()


@pytest.mark.parametrize("function", range(1, 25))
def test_values_agree_with_cocoex_at_random_points(suite, function):
    rng = np.random.default_rng(function)
    for n in (2, 5, 10):
        for instance in (1, 3):
            problem = optframe.make_problem(f"bbob:f{function}(n={n}, instance={instance})")
            X = rng.uniform(-5, 5, (20, n))
            coco = suite.get_problem_by_function_dimension_instance(function, n, instance)
            reference = np.array([coco(x) for x in X])
            coco.free()
            np.testing.assert_array_equal(problem.evaluate(X), reference)  # one batch call
            assert problem.evaluate(X[0]) == reference[0]  # and a single point


@pytest.mark.parametrize("function", range(1, 25))
def test_f_of_x_opt_is_f_opt(function):
    for n, instance in ((2, 1), (5, 2), (20, 5)):
        p = BBOBProblem(function, n, instance)
        assert p.x_star.shape == (1, n) and np.all(np.abs(p.x_star) <= 5)
        assert p.evaluate(p.x_star[0]) == pytest.approx(p.f_star, abs=1e-12)
        assert p.judge(p.x_star[0], float(p.evaluate(p.x_star[0])))


def test_the_published_check_value():
    p = optframe.make_problem("bbob:f1(n=5, instance=1)")
    assert p.evaluate(np.zeros(5)) == pytest.approx(92.30397568, abs=1e-8)


def test_names_aliases_bounds_and_groups():
    assert optframe.make_problem("bbob:rastrigin(n=5)").name == "bbob:f3(n=5, instance=1)"
    p = optframe.make_problem("bbob:f15(n=10, instance=3)")
    assert (p.n, p.function, p.instance) == (10, 15, 3)
    assert np.all(p.lower == -5) and np.all(p.upper == 5)
    assert optframe.make_problem("bbob:function(id=15, n=10, instance=3)").f_star == p.f_star
    assert len(NAMES) == 24 and sorted(i for g in GROUPS.values() for i in g) == list(range(1, 25))
    assert p.describe()["group"] == "multimodal"
    assert optframe.make_problem("bbob:f21").describe()["group"] == "weakly-structured"
    assert pickle.loads(pickle.dumps(p)).evaluate(np.ones(10)) == p.evaluate(np.ones(10))


@pytest.mark.parametrize(
    "spec, match",
    [
        ("bbob:function(id=25)", r"function id = 25 is outside 1-24"),
        ("bbob:function(id=0)", r"function id = 0 is outside 1-24"),
        ("bbob:f3(n=1)", r"n \(the dimension\) = 1 is outside >= 2"),
        ("bbob:f3(instance=0)", r"instance = 0 is outside >= 1"),
        ("bbob:f3(n=2.5)", r"n \(the dimension\) must be an integer, got 2.5"),
    ],
)
def test_bad_input_is_one_clear_line(spec, match):
    with pytest.raises(ParameterError, match=match):
        optframe.make_problem(spec)


def test_unknown_function_name_suggests():
    with pytest.raises(UnknownNameError, match="bbob:f2"):
        optframe.make_problem("bbob:f25")


def test_missing_cocoex_names_the_pip_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "cocoex", None)
    with pytest.raises(MissingExtraError, match=r'pip install "optframe\[bbob\]"'):
        optframe.make_problem("bbob:f1(n=2)")


def test_a_run_on_bbob_counts_and_stops_at_the_target():
    p = optframe.make_problem("bbob:f1(n=5, instance=1)")
    r = optframe.minimize(p, method="cma", seed=1, max_evals=5000, target=p.f_star + 1e-8)
    assert r.success and r.stop_reason == "target" and r.nfev < 5000


def test_the_study_files_groups_are_the_familys():
    from optframe.studies.study import SUITE_GROUPS

    assert {g: range(a, b + 1) for a, b, g in SUITE_GROUPS["bbob"]} == GROUPS
