"""optframe.minimize end to end: callables, problems, registry names, options, seeding."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from scipy.optimize import Bounds

import optframe

RS = "random_search"


def sphere(x):
    return float(np.dot(x - 0.25, x - 0.25))


def test_scalar_callable():
    res = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=0, max_evals=2000)
    assert res.nfev == 2000 and res.stop_reason == "budget"
    assert res.fun < 1e-2
    assert res.fun == sphere(res.x)
    assert res.success is None  # no known optimum and no target: no judge, no claim (issue 14 item 2)


def test_vectorised_callable_and_scipy_bounds():
    calls = []

    def batch(X):
        calls.append(X.shape)
        return ((X - 0.25) ** 2).sum(axis=1)

    res = optframe.minimize(
        batch, Bounds([-1, -1], [1, 1]), vectorized=True, method=RS, seed=0, max_evals=500, batch=50
    )
    assert all(shape[0] == 50 for shape in calls) and res.nfev == 500


def test_same_seed_same_result():
    a = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=11, max_evals=300)
    b = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=11, max_evals=300)
    c = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=12, max_evals=300)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, c.x)


def test_generator_and_seed_sequence_are_accepted():
    rng = np.random.default_rng(5)
    res = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=rng, max_evals=100)
    assert res.nfev == 100
    res2 = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=np.random.SeedSequence(5), max_evals=100)
    assert res2.nfev == 100


def test_problem_object_with_known_optimum_is_judged():
    problem = optframe.FunctionProblem(sphere, [(-1, 1)] * 2, f_star=0.0, name="quad")
    res = optframe.minimize(problem, method=RS, seed=0, max_evals=50, target=10.0)
    assert res.stop_reason == "target"
    assert res.success is False  # the target stopped it, but f is not within 1e-6 of f*
    res = optframe.minimize(problem, method=RS, seed=0, max_evals=50, target=10.0, success_atol=10.0)
    assert res.success is True


def test_registry_name(monkeypatch):
    class Quad(optframe.Problem):
        """A quadratic."""

        def __init__(self, n: int = 2):
            super().__init__(-1, 1, n=n, name=f"quad({n})", f_star=0.0, x_star=np.zeros(n))

        def _evaluate(self, X):
            return (X**2).sum(axis=1)

    optframe.register_problem("test:quad", Quad)
    try:
        res = optframe.minimize("test:quad(n=3)", method=RS, seed=0, max_evals=100)
        assert res.problem == "quad(3)" and res.x.shape == (3,)
        with pytest.raises(optframe.UnknownNameError, match="unknown parameter 'nn'; did you mean 'n'"):
            optframe.make_problem("test:quad(nn=3)")
    finally:
        optframe.registry.problems.remove("test:quad")


def test_callback_sees_iterations_and_can_stop():
    seen = []
    res = optframe.minimize(
        sphere,
        [(-1, 1)] * 2,
        method=RS,
        seed=0,
        max_evals=10_000,
        callback=lambda info: seen.append(info.nit) or info.nit == 3,
    )
    assert seen == [1, 2, 3] and res.stop_reason == "callback" and res.nit == 3


def test_max_iter_and_time():
    res = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=0, max_evals=None, max_iter=4)
    assert res.nit == 4 and res.stop_reason == "max_iter" and res.nfev == 400
    res = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=0, max_evals=None, max_time=0.05)
    assert res.stop_reason == "time"


def test_chain_shares_one_budget_and_reports_stages():
    res = optframe.minimize(
        sphere, [(-1, 1)] * 2, method="random_search(max_iter=2)>random_search(batch=10)", seed=0, max_evals=250
    )
    assert [s.nfev for s in res.stages] == [200, 50]
    assert res.nfev == 250 and res.stop_reason == "budget"
    assert res.stages[0].stop_reason == "max_iter"
    assert res.stages[1].fun == res.fun <= res.stages[0].fun
    assert res.method == "random_search(max_iter=2)>random_search(batch=10)"


def test_multistart_stage_refines_the_top_points():
    class Fixed(optframe.Algorithm):
        """Hands over a fixed population."""

        name = "test_population"
        stochastic = False

        def run(self, evaluator, start, rng, stopping):
            X = np.array([[0.9, 0.9], [0.2, 0.3], [-0.5, 0.5], [0.25, 0.25]])
            return optframe.Outcome("converged", population=X, population_f=evaluator.batch(X))

    optframe.register_algorithm("test_population", Fixed)
    try:
        res = optframe.minimize(
            sphere,
            [(-1, 1)] * 2,
            method="test_population>random_search(max_iter=1, batch=5, top=2)",
            seed=0,
            max_evals=100,
        )
    finally:
        optframe.registry.algorithms.remove("test_population")
    refine = res.stages[1]
    assert refine.nfev == 10  # 2 starts x 5 points
    assert refine.population.shape == (2, 2)
    # each refined point is at least as good as the start it came from
    assert refine.population_f[0] <= 0.0 and refine.population_f[1] <= sphere(np.array([0.2, 0.3]))
    assert "2 starts" in refine.message


def test_result_to_dict_is_plain_data():
    import json

    res = optframe.minimize(sphere, [(-1, 1)] * 2, method=RS, seed=0, max_evals=20)
    d = res.to_dict()
    json.dumps(d)
    assert d["nfev"] == 20 and isinstance(d["x"], list)


def test_default_method_is_the_auto_portfolio():
    res = optframe.minimize(lambda x: float(np.dot(x - 0.25, x - 0.25)), [(-1, 1)] * 2, seed=0)
    from optframe.minimize import DEFAULT_METHOD

    assert res.method == DEFAULT_METHOD == "auto"
    assert len(res.stages) > 3 and res.fun < 1e-10 and res.nfev == 10_000  # global and local stages, whole budget


def test_the_docstring_examples_run():
    import doctest

    import optframe.minimize as _  # noqa: F401 (the module, shadowed on the package by the function)

    module = sys.modules["optframe.minimize"]
    runner = doctest.DocTestRunner()
    for test in doctest.DocTestFinder().find(module.minimize, "minimize", globs={}):
        runner.run(test)
    assert runner.tries >= 4 and runner.failures == 0
