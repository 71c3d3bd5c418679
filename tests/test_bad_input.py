"""Bad input gets a ValueError/TypeError that names the bad value, never a deep numpy traceback."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
import optframe.bounds
from optframe.errors import BoundsError, OutOfBoundsError, ParameterError, ShapeError, SpecError, UnknownNameError


def sphere(x):
    return float(np.dot(x, x))


def test_lower_above_upper():
    with pytest.raises(BoundsError, match=r"lower bound 2.0 > upper bound 1.0 for variable 1"):
        optframe.minimize(sphere, [(0, 1), (2, 1)])


def test_nan_bounds():
    with pytest.raises(BoundsError, match="upper bound 0 is NaN"):
        optframe.minimize(sphere, [(0, float("nan"))])


def test_infinite_bounds_where_finite_ones_are_needed():
    with pytest.raises(
        BoundsError, match=r"random_search .*needs finite bounds, but variable 0 has bounds \[-inf, 1.0\]"
    ):
        optframe.minimize(sphere, [(None, 1), (0, 1)], method="random_search")


def test_bounds_that_are_not_pairs():
    with pytest.raises(BoundsError, match=r"bounds\[1\] = \(1,\) is not a \(min, max\) pair"):
        optframe.minimize(sphere, [(0, 1), (1,)])
    with pytest.raises(BoundsError, match="bounds are required"):
        optframe.minimize(sphere)


def test_bounds_shape_mismatch():
    with pytest.raises(BoundsError, match=r"lower bounds have shape \(2,\) but upper bounds have shape \(3,\)"):
        optframe.FunctionProblem(sphere, lower=[0, 0], upper=[1, 1, 1])
    with pytest.raises(BoundsError, match=r"upper bounds have shape \(2,\), expected \(3,\)"):
        optframe.bounds.check_bounds([0, 0, 0], [1, 1], n=3)


def test_x0_outside_the_bounds():
    with pytest.raises(
        OutOfBoundsError, match=r"x0 \[0.5, 3\] is outside the bounds: variable 1 = 3.0 not in \[0.0, 1.0\]"
    ):
        optframe.minimize(sphere, [(0, 1), (0, 1)], x0=[0.5, 3])


def test_x0_wrong_shape():
    with pytest.raises(ShapeError, match=r"x0 has shape \(3,\), expected \(2,\) or \(m, 2\)"):
        optframe.minimize(sphere, [(0, 1), (0, 1)], x0=[0.5, 0.5, 0.5])


def test_objective_returning_an_array_for_a_scalar_call():
    with pytest.raises(ShapeError, match="must return one number"):
        optframe.minimize(lambda x: x, [(0, 1), (0, 1)], seed=0)


def test_unknown_method_suggests_the_closest():
    with pytest.raises(UnknownNameError, match=r"unknown algorithm 'random_serch'; did you mean 'random_search'\?"):
        optframe.minimize(sphere, [(0, 1)], method="random_serch")


def test_unknown_parameter_suggests_the_closest():
    with pytest.raises(
        ParameterError,
        match=r"random_search: unknown parameter 'bach'; did you mean 'batch'\? "
        r"Valid parameters: batch, max_iter",
    ):
        optframe.minimize(sphere, [(0, 1)], method="random_search(bach=3)")


def test_parameter_of_the_wrong_type_or_range():
    with pytest.raises(ParameterError, match=r"batch must be int; got 'many'"):
        optframe.make_algorithm("random_search(batch='many')")
    with pytest.raises(ParameterError, match=r"batch = 0 is outside \[1, inf\]"):
        optframe.make_algorithm("random_search(batch=0)")
    with pytest.raises(ParameterError, match="must be int"):
        optframe.make_algorithm("random_search(batch=2.5)")


@pytest.mark.parametrize(
    "spec, message",
    [
        ("random_search(", "unbalanced '\\('"),
        ("random_search)", "unbalanced '\\)'"),
        ("random_search>", "empty stage"),
        ("random_search(3)", "key=value"),
        ("random_search(batch=3, batch=4)", "given twice"),
        ("random_search(batch=f(3))", "not a literal"),
        ("9lives", "bad name"),
        ("random_search(batch='x)", "unterminated string"),
        ("random_search(batch=)", "cannot parse"),
    ],
)
def test_malformed_spec_strings(spec, message):
    with pytest.raises(SpecError, match=message):
        optframe.make_algorithm(spec)


def test_options_for_a_chain_are_ambiguous():
    with pytest.raises(ParameterError, match="ambiguous"):
        optframe.minimize(sphere, [(0, 1)], method="random_search>random_search", batch=3)


def test_bad_stopping_rules():
    with pytest.raises(ValueError, match="max_evals must be a positive integer, got -5"):
        optframe.minimize(sphere, [(0, 1)], max_evals=-5)
    with pytest.raises(ValueError, match="gtol must be a positive number"):
        optframe.minimize(sphere, [(0, 1)], gtol=0)


def test_never_ending_run_is_refused():
    with pytest.raises(ParameterError, match="never stops by itself"):
        optframe.minimize(sphere, [(0, 1)], method="random_search", max_evals=None)


def test_bad_seed():
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        optframe.minimize(sphere, [(0, 1)], seed=-1)


def test_not_callable():
    with pytest.raises(TypeError, match="fun must be callable"):
        optframe.minimize(42, [(0, 1)])


def test_problem_shape_errors():
    problem = optframe.FunctionProblem(sphere, [(0, 1)] * 3)
    with pytest.raises(ShapeError, match=r"X has shape \(2, 2\), expected \(3,\) or \(k, 3\)"):
        problem.evaluate(np.zeros((2, 2)))
