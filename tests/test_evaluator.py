"""The evaluator: exact counts and budget, bounds, NaN policy, user exceptions, FD gradients."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import optframe
from optframe.errors import (
    BudgetExhausted,
    CallbackStop,
    ObjectiveError,
    OutOfBoundsError,
    ShapeError,
    TargetReached,
    TimeLimitReached,
)
from optframe.evaluator import Evaluator, NonFiniteStop

from support import SHIFT, make_sphere


def test_counts_and_best_point(sphere):
    problem, rec = sphere
    ev = Evaluator(problem)
    f1 = ev(np.zeros(3))
    values = ev.batch(np.array([SHIFT, np.ones(3)]))
    g = ev.grad(np.zeros(3))
    assert f1 == pytest.approx(0.14)
    assert values[0] == 0.0
    assert ev.nfev == 3 == rec.nfev
    assert ev.njev == 1 == rec.grad_calls
    np.testing.assert_array_equal(ev.best_x, SHIFT)
    np.testing.assert_allclose(g, -2 * SHIFT)
    # the trace records the count at which each improvement was evaluated
    np.testing.assert_array_equal(ev.trace, [[1, f1], [2, 0.0]])


def test_budget_is_exact_for_a_batch_that_crosses_it(sphere):
    problem, rec = sphere
    ev = Evaluator(problem, max_evals=5)
    ev.batch(np.zeros((3, 3)))
    X = np.tile(SHIFT, (4, 1))
    X[1] = SHIFT  # the best point is within the budget
    with pytest.raises(BudgetExhausted):
        ev.batch(X)
    assert ev.nfev == 5 == rec.nfev
    assert ev.best_f == 0.0
    with pytest.raises(BudgetExhausted):
        ev(np.zeros(3))
    assert rec.nfev == 5


def test_the_last_evaluation_in_budget_is_returned(sphere):
    problem, _ = sphere
    ev = Evaluator(problem, max_evals=2)
    ev(np.zeros(3))
    assert ev(SHIFT) == 0.0  # the algorithm gets the value that exactly meets the budget
    with pytest.raises(BudgetExhausted):
        ev.batch(np.zeros((1, 3)))


def test_points_outside_the_bounds_are_refused_and_not_counted(sphere):
    problem, rec = sphere
    ev = Evaluator(problem)
    with pytest.raises(OutOfBoundsError, match=r"variable 1 = 1.5 not in \[-1.0, 1.0\]"):
        ev(np.array([0.0, 1.5, 0.0]))
    with pytest.raises(OutOfBoundsError, match="variable 2"):
        ev.batch(np.array([[0, 0, 0], [0, 0, -2.0]]))
    with pytest.raises(OutOfBoundsError):
        ev(np.array([0.0, np.nan, 0.0]))
    assert ev.nfev == 0 == rec.nfev


def test_shape_errors_name_the_shape(sphere):
    problem, _ = sphere
    ev = Evaluator(problem)
    with pytest.raises(ShapeError, match=r"\(2,\)"):
        ev(np.zeros(2))
    with pytest.raises(ShapeError, match=r"\(4, 2\)"):
        ev.batch(np.zeros((4, 2)))


def _nan_problem(value):
    return optframe.FunctionProblem(lambda x: value if x[0] > 0.5 else float(x @ x), [(-1, 1)] * 2, name="nanny")


def test_nan_stops_the_run_with_the_point_named():
    ev = Evaluator(_nan_problem(float("nan")))
    ev(np.array([0.1, 0.1]))
    with pytest.raises(NonFiniteStop, match=r"nanny: objective returned nan at x = \[0.90000000000000002, 0"):
        ev(np.array([0.9, 0.0]))
    assert ev.nfev == 2
    np.testing.assert_array_equal(ev.best_x, [0.1, 0.1])


def test_nan_in_a_batch_keeps_the_finite_best_before_stopping():
    ev = Evaluator(_nan_problem(float("nan")))
    with pytest.raises(NonFiniteStop):
        ev.batch(np.array([[0.9, 0.0], [0.2, 0.0]]))
    np.testing.assert_array_equal(ev.best_x, [0.2, 0.0])


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_inf_policy_treats_nan_and_inf_as_worst(value):
    ev = Evaluator(_nan_problem(value), nonfinite="inf")
    assert ev(np.array([0.9, 0.0])) == math.inf
    values = ev.batch(np.array([[0.9, 0.0], [0.2, 0.0]]))
    assert values[0] == math.inf and values[1] == pytest.approx(0.04)
    np.testing.assert_array_equal(ev.best_x, [0.2, 0.0])


def test_minus_inf_always_stops():
    ev = Evaluator(_nan_problem(-float("inf")), nonfinite="inf")
    with pytest.raises(NonFiniteStop):
        ev(np.array([0.9, 0.0]))


def test_minimize_reports_nonfinite_as_a_result_not_a_traceback():
    res = optframe.minimize(_nan_problem(float("nan")), method="random_search", seed=0, max_evals=500)
    assert res.stop_reason == "nonfinite"
    assert res.success is None  # no known optimum: no judge (issue 14 item 2)
    assert "objective returned nan" in res.message
    assert np.all(np.isfinite(res.x))


def test_user_exception_is_wrapped_with_the_failing_point():
    def boom(x):
        if x[1] > 0:
            raise ZeroDivisionError("bad luck")
        return 0.0

    ev = Evaluator(optframe.FunctionProblem(boom, [(-1, 1)] * 2, name="boomer"))
    with pytest.raises(
        ObjectiveError, match=r"boomer: user function raised ZeroDivisionError: bad luck at x = \[0.5, 0.25\]"
    ) as info:
        ev(np.array([0.5, 0.25]))
    np.testing.assert_array_equal(info.value.x, [0.5, 0.25])
    assert isinstance(info.value.__cause__, ZeroDivisionError)


def test_exception_in_a_vectorised_problem_names_the_batch():
    class Broken(optframe.Problem):
        def _evaluate(self, X):
            raise RuntimeError("kaput")

    ev = Evaluator(Broken(-1, 1, n=2, name="broken"))
    with pytest.raises(
        ObjectiveError, match=r"broken: objective raised RuntimeError: kaput at x = \[0, 0\] \(in a batch of 3\)"
    ):
        ev.batch(np.zeros((3, 2)))


def test_finite_difference_gradient_is_counted_and_accurate():
    problem, rec = make_sphere(with_gradient=False)
    ev = Evaluator(problem)
    x = np.array([0.5, 0.5, -0.5])
    g = ev.grad(x)
    np.testing.assert_allclose(g, 2 * (x - SHIFT), rtol=1e-8)
    assert ev.nfev == 6 == rec.nfev and ev.njev == 1


def test_finite_differences_stay_inside_the_bounds_at_a_bound():
    problem, rec = make_sphere(with_gradient=False)
    ev = Evaluator(problem)
    x = np.array([1.0, -1.0, 0.0])
    g = ev.grad(x)
    assert np.all(rec.all_points <= 1.0) and np.all(rec.all_points >= -1.0)
    np.testing.assert_allclose(g, 2 * (x - SHIFT), rtol=1e-5)


def test_value_and_grad_counts_one_of_each(sphere):
    problem, rec = sphere
    ev = Evaluator(problem, max_evals=1)
    f, g = ev.value_and_grad(SHIFT)
    assert (f, ev.nfev, ev.njev) == (0.0, 1, 1)
    with pytest.raises(BudgetExhausted):
        ev.value_and_grad(SHIFT)


def test_target_ends_the_run(sphere):
    problem, _ = sphere
    ev = Evaluator(problem, target=0.01)
    ev(np.zeros(3))
    with pytest.raises(TargetReached):
        ev(SHIFT)
    assert ev.best_f == 0.0


def test_time_limit_ends_the_run(sphere):
    problem, _ = sphere
    ev = Evaluator(problem, max_time=1e-9)
    with pytest.raises(TimeLimitReached):
        ev.batch(np.zeros((2, 3)))


def test_callback_can_stop(sphere):
    problem, _ = sphere
    seen = []
    ev = Evaluator(problem, callback=lambda info: seen.append(info.nit) or info.nit >= 2)
    ev.iteration()
    with pytest.raises(CallbackStop):
        ev.iteration()
    assert seen == [1, 2]


def test_bad_evaluator_options(sphere):
    problem, _ = sphere
    with pytest.raises(ValueError, match="nonfinite"):
        Evaluator(problem, nonfinite="ignore")
    with pytest.raises(ValueError, match="max_evals"):
        Evaluator(problem, max_evals=0)
    with pytest.raises(TypeError, match="Problem"):
        Evaluator(lambda x: x)


# --------------------------------------------------------------------- properties
bounds_strategy = st.lists(st.tuples(st.floats(-100, 100), st.floats(0, 50)), min_size=1, max_size=5)


@settings(max_examples=60, deadline=None)
@given(
    bounds=bounds_strategy,
    budget=st.integers(1, 40),
    sizes=st.lists(st.integers(1, 12), min_size=1, max_size=10),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_budget_counts_and_bounds(bounds, budget, sizes, seed):
    lower = np.array([b[0] for b in bounds])
    upper = lower + np.array([b[1] for b in bounds])
    calls = []
    problem = optframe.FunctionProblem(
        lambda X: calls.append(len(X)) or X.sum(axis=1), lower=lower, upper=upper, vectorized=True
    )
    ev = Evaluator(problem, max_evals=budget)
    rng = np.random.default_rng(seed)
    returned = 0
    for k in sizes:
        X = lower + rng.random((k, lower.size)) * (upper - lower)
        try:
            returned += len(ev.batch(X))
        except BudgetExhausted:
            break
    # no value past the budget reaches the algorithm, and the counts are exact
    assert returned <= budget
    assert ev.nfev == sum(calls) <= budget
    assert ev.nfev == min(budget, sum(sizes))
    if ev.best_x is not None:
        assert np.all(ev.best_x >= lower) and np.all(ev.best_x <= upper)


@settings(max_examples=60, deadline=None)
@given(bounds=bounds_strategy, offset=st.floats(1e-6, 10), index=st.integers(0, 4), above=st.booleans())
def test_property_any_point_outside_is_refused(bounds, offset, index, above):
    lower = np.array([b[0] for b in bounds])
    upper = lower + np.array([b[1] for b in bounds])
    index %= lower.size
    x = (lower + upper) / 2
    x[index] = upper[index] + offset if above else lower[index] - offset
    ev = Evaluator(optframe.FunctionProblem(lambda x: 0.0, lower=lower, upper=upper))
    with pytest.raises(OutOfBoundsError):
        ev(x)
    with pytest.raises(OutOfBoundsError):
        ev.batch(x[None, :])
    assert ev.nfev == 0


def test_plus_inf_is_an_ordinary_worst_value():
    ev = Evaluator(_nan_problem(float("inf")))
    assert ev(np.array([0.9, 0.0])) == math.inf
    assert ev.best_x is None  # +inf never becomes the best point
    values = ev.batch(np.array([[0.9, 0.0], [0.2, 0.0]]))
    assert values[0] == math.inf
    np.testing.assert_array_equal(ev.best_x, [0.2, 0.0])


def test_per_variable_bounds_are_checked_in_batches():
    problem = optframe.FunctionProblem(lambda X: X.sum(axis=1), lower=[0, -5], upper=[1, 5], vectorized=True)
    ev = Evaluator(problem)
    ev.batch(np.array([[0.5, 4.0]]))
    with pytest.raises(OutOfBoundsError, match="variable 0 = 2.0"):
        ev.batch(np.array([[0.5, 4.0], [2.0, 0.0]]))
    with pytest.raises(OutOfBoundsError):
        ev.batch(np.array([[np.nan, 0.0]]))


def test_trace_records_every_improvement_inside_a_batch(sphere):
    problem, _ = sphere
    ev = Evaluator(problem)
    ev(np.zeros(3))  # f = 0.14
    X = np.array([SHIFT + 0.3, SHIFT + 0.2, SHIFT + 0.25, SHIFT + 0.1, SHIFT])
    ev.batch(X)
    np.testing.assert_array_equal(ev.trace[:, 0], [1, 3, 5, 6])
    np.testing.assert_allclose(ev.trace[1:, 1], [0.12, 0.03, 0.0])


def test_target_inside_a_batch_is_hit_at_the_exact_count(sphere):
    problem, _ = sphere
    ev = Evaluator(problem, target=0.05)
    with pytest.raises(TargetReached):
        ev.batch(np.array([SHIFT + 0.3, SHIFT + 0.1, SHIFT]))
    # the first hit (evaluation 2) is in the trace; the batch's best is still kept
    np.testing.assert_array_equal(ev.trace[:, 0], [1, 2, 3])
    assert ev.best_f == 0.0


def test_bounds_check_holds_for_every_batch_size_and_at_one_ulp(monkeypatch):
    """The batch bounds check keeps (k, n) copies of the bounds for a few batch sizes; it must
    give the same answer for new sizes, after the cache is cleared, and for batches too large
    to cache, down to one ulp outside a bound."""
    import optframe.bounds as bounds_module

    monkeypatch.setattr(bounds_module, "_CACHE_ELEMENTS", 40)  # 20 rows of n = 2
    lower, upper = np.array([-1.0, 2.0]), np.array([1.0, 3.0])
    ev = Evaluator(optframe.FunctionProblem(lambda X: X.sum(axis=1), lower=lower, upper=upper, vectorized=True))
    rng = np.random.default_rng(3)
    for k in [1, 2, 3, 5, 8, 13, 21, 34, 2, 1, 13]:  # more sizes than the cache keeps, and uncached ones
        X = rng.uniform(lower, upper, (k, 2))
        X[0] = lower if k % 2 else upper  # exactly on a bound is inside
        assert ev.batch(X).shape == (k,)
        for col, bound, towards in [(0, lower, -np.inf), (1, upper, np.inf)]:
            Y = X.copy()
            Y[-1, col] = np.nextafter(bound[col], towards)
            with pytest.raises(OutOfBoundsError, match=f"variable {col} = "):
                ev.batch(Y)
    assert len(ev._box._cache) <= bounds_module._CACHE_SIZES
    assert all(k * 2 <= 40 for k in ev._box._cache)
    lo, up = ev.bounds_for(7)  # what algorithms get: the bounds in the batch's shape, read-only
    np.testing.assert_array_equal(lo, np.tile(lower, (7, 1)))
    np.testing.assert_array_equal(up, np.tile(upper, (7, 1)))
    with pytest.raises(ValueError):
        lo[0, 0] = 5.0


@pytest.mark.parametrize("k", [5, 31, 33, 200])
def test_a_batch_records_the_same_trace_as_one_point_at_a_time(k):
    """Small batches find their records with a Python loop, large ones with a running minimum:
    both must give exactly the trace of evaluating the points one by one."""
    problem = optframe.FunctionProblem(lambda x: float(np.sum(x * x)), lower=[-1, -1], upper=[1, 1])
    X = np.random.default_rng(k).uniform(-1, 1, (k, 2))
    one_by_one, batched = Evaluator(problem), Evaluator(problem)
    one_by_one(np.array([0.9, 0.9]))
    batched(np.array([0.9, 0.9]))
    for x in X:
        one_by_one(x)
    batched.batch(X)
    np.testing.assert_array_equal(batched.trace, one_by_one.trace)
    np.testing.assert_array_equal(batched.best_x, one_by_one.best_x)


def test_box_check_agrees_with_the_plain_test(monkeypatch):
    """BoxCheck's cheap tests (cached (k, n) bounds compared as bytes, Python comparisons for a
    short point, the plain test for batches too large to cache) against the obvious numpy one."""
    import optframe.bounds as bounds_module
    from optframe.bounds import BoxCheck

    monkeypatch.setattr(bounds_module, "_CACHE_ELEMENTS", 200)
    rng = np.random.default_rng(5)
    for n in (1, 6, 40):  # 40 > _SMALL_N: a point is checked by numpy
        lower = rng.uniform(-2.0, 0.0, n)
        upper = lower + rng.uniform(0.0, 2.0, n)
        box = BoxCheck(lower, upper)
        for k in (1, 3, 10, 3, 50):  # 50 x 40 is too large to cache
            X = rng.uniform(lower, upper, (k, n))
            for _ in range(5):
                Y = X.copy()
                i, j = rng.integers(k), rng.integers(n)
                Y[i, j] = rng.choice(
                    [lower[j], upper[j], np.nextafter(lower[j], -np.inf), np.nextafter(upper[j], np.inf), np.nan]
                )
                plain = bool(((Y >= lower) & (Y <= upper)).all())
                assert box.contains(Y) == plain
                assert [box.contains_point(y) for y in Y] == [bool(((y >= lower) & (y <= upper)).all()) for y in Y]
