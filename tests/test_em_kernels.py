"""The compiled EM kernels (Eqs. 6-8) against the numpy transcription in em_reference.py: random
populations to tight tolerance, and the edge cases (coincident points, equal values, infinite
values, m = 2, one dimension, corners, nearly coincident points)."""

from __future__ import annotations

import numpy as np
import pytest

import optframe
from optframe.algorithms import _em_kernels as K
from optframe.algorithms.em import iterate

import em_reference as ref

RTOL = 1e-12


def kernel_step(X, f, lam, lower, upper):
    Y, moved = np.empty_like(X), np.empty(len(X) - 1, dtype=np.int64)
    count = K.step(X, f, lam, lower, upper, Y, moved)
    return Y, moved[:count]


def population(rng, m, n, lower=-5.0, upper=5.0):
    lo, up = np.full(n, lower), np.full(n, upper)
    return lo + rng.random((m, n)) * (up - lo), lo, up


def assert_close(actual, expected):
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * scale)


@pytest.mark.parametrize("m, n", [(2, 1), (2, 3), (3, 1), (10, 2), (20, 5), (13, 30)])
@pytest.mark.parametrize("seed", range(3))
def test_kernels_match_the_numpy_reference_on_random_populations(m, n, seed):
    rng = np.random.default_rng(seed)
    X, lo, up = population(rng, m, n)
    f = rng.normal(size=m) ** 2
    f[0] = f.min() - 0.1  # best first, as EM keeps it
    q = K.charges(f, n)
    assert_close(q, ref.charges(f, n))
    F = K.total_force(X, f, q)
    assert_close(F, ref.total_force(X, f, q))
    lam = rng.random(m)
    Y, moved = kernel_step(X, f, lam, lo, up)
    assert_close(Y, ref.step(X, f, lam, lo, up))
    np.testing.assert_array_equal(moved, np.arange(1, m))
    assert Y[0].tolist() == X[0].tolist()
    assert np.all((Y >= lo) & (Y <= up))


def test_equal_values_give_unit_charges_and_mutual_repulsion():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    f = np.full(3, 4.0)
    q = K.charges(f, 2)
    np.testing.assert_array_equal(q, [1.0, 1.0, 1.0])
    F = K.total_force(X, f, q)
    assert_close(F, ref.total_force(X, f, q))
    assert F[1, 0] > 0 and F[2, 1] > 0  # pushed away from the others (ties repel)


def test_infinite_values_have_no_charge_and_do_not_move():
    f = np.array([1.0, np.inf, 2.0, 3.0])
    q = K.charges(f, 2)
    assert q[1] == 0.0
    assert_close(q, ref.charges(f, 2))
    np.testing.assert_array_equal(K.charges(np.full(3, np.inf), 2), np.ones(3))
    rng = np.random.default_rng(4)
    X, lo, up = population(rng, 4, 2)
    Y, moved = kernel_step(X, f, rng.random(4), lo, up)
    assert moved.tolist() == [2, 3]  # row 1 feels no force (q = 0) and stays
    assert Y[1].tolist() == X[1].tolist()


def test_a_denormal_spread_keeps_charges_finite():
    f = np.zeros(10)
    f[3] = 5e-324  # -n / total would overflow to -inf, and 0 * -inf is NaN
    q = K.charges(f, 2)
    assert np.all(np.isfinite(q)) and q.max() == 1.0
    assert_close(q, ref.charges(f, 2))


def test_coincident_points_exert_no_force_on_each_other():
    X = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    f = np.array([1.0, 2.0, 3.0])
    q = K.charges(f, 2)
    F = K.total_force(X, f, q)
    assert np.all(np.isfinite(F))
    assert_close(F, ref.total_force(X, f, q))
    assert F[2, 0] < 0 and F[2, 1] == 0  # point 2 is attracted by both better points, towards -x
    assert F[1, 0] < 0  # point 1 feels only point 2's repulsion


def test_all_points_coincident_nothing_moves():
    X = np.full((4, 3), 0.5)
    f = np.array([0.0, 1.0, 2.0, 3.0])
    Y, moved = kernel_step(X, f, np.full(4, 0.5), np.zeros(3), np.ones(3))
    assert moved.size == 0
    np.testing.assert_array_equal(Y, X)


def test_nearly_coincident_points_move_finitely_inside_the_box():
    X = np.array([[0.0, 0.0], [1e-160, 0.0], [0.5, 0.5]])
    f = np.array([0.0, 1.0, 2.0])
    F = K.total_force(X, f, K.charges(f, 2))
    assert np.all(np.isfinite(F)) and abs(F[1, 0]) > 1e140  # huge (the clamped distance), finite
    Y, moved = kernel_step(X, f, np.full(3, 0.5), np.full(2, -1.0), np.ones(2))
    assert moved.tolist() == [1, 2] and np.all(np.isfinite(Y))
    assert Y[1, 0] == pytest.approx(-0.5)  # attracted towards -x: half-way to the lower bound


def test_a_point_in_a_corner_stays_inside_the_box():
    X = np.array([[0.0, 0.0], [1.0, -1.0], [-1.0, 1.0]])
    f = np.array([0.0, 1.0, 1.0])
    lo, up, lam = np.full(2, -1.0), np.ones(2), np.ones(3)
    Y, _ = kernel_step(X, f, lam, lo, up)
    assert_close(Y, ref.step(X, f, lam, lo, up))
    assert np.all((Y >= lo) & (Y <= up))


def test_move_leaves_best_and_forceless_rows_and_reports_the_moved_ones():
    X = np.array([[1.0, 3.0], [1.0, 1.0], [2.0, 2.0]])
    F = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    lam = np.array([0.3, 0.7, 0.5])
    lo, up = np.full(2, -10.0), np.full(2, 10.0)
    Y, moved = np.empty_like(X), np.empty(2, dtype=np.int64)
    assert K.move(X, F, lam, lo, up, Y, moved) == 1 and moved[0] == 2
    np.testing.assert_array_equal(Y, ref.move(X, F, lam, lo, up))
    assert Y[2].tolist() == [2.0, 2.0 + 0.5 * 8.0]  # lambda * R_NG towards the upper bound


def test_iterate_evaluates_only_the_moved_points_through_the_evaluator():
    seen = []

    def sphere(X):
        seen.append(X.copy())
        return (X**2).sum(axis=1)

    problem = optframe.FunctionProblem(sphere, [(-1, 1)] * 2, vectorized=True)
    ev = optframe.Evaluator(problem)
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5, 2))
    f = ev.batch(X)
    order = np.argsort(f)
    X, f = X[order].copy(), f[order].copy()
    lam = np.random.default_rng(1).random(5)
    expected = ref.step(X, f, lam, ev.lower, ev.upper)
    Y = iterate(ev, X, f, np.random.default_rng(1))  # draws the same lambdas
    assert ev.nfev == 5 + 4 and len(seen) == 2
    assert_close(np.sort(seen[1], axis=0), np.sort(expected[1:], axis=0))
    np.testing.assert_allclose(f, (Y**2).sum(axis=1))
    assert f[0] == f.min()  # best first again


@pytest.mark.parametrize("size", [1e200, 1e-320])
def test_move_normalises_huge_and_denormal_forces(size):
    X = np.zeros((2, 2))
    F = np.array([[0.0, 0.0], [size, -size]])  # ||F||^2 would overflow to inf, or underflow to 0
    Y, moved = np.empty_like(X), np.empty(1, dtype=np.int64)
    assert K.move(X, F, np.ones(2), np.full(2, -1.0), np.ones(2), Y, moved) == 1
    np.testing.assert_allclose(Y[1], [2**-0.5, -(2**-0.5)], rtol=1e-15)


@pytest.mark.parametrize("all_points", [True, False])
@pytest.mark.parametrize("m, n", [(2, 1), (10, 2), (7, 5)])
def test_local_search_is_the_reference_bit_for_bit(all_points, m, n):
    """Elementwise arithmetic only: the kernels reproduce the numpy search exactly, draws,
    batches and all (the corner start makes some trials hit the bounds)."""
    from optframe.algorithms.em import local_search

    problem = optframe.FunctionProblem(lambda X: ((X - 0.3) ** 2).sum(axis=1), [(-1, 1)] * n, vectorized=True)
    results = []
    for search in (local_search, ref.local_search):
        ev = optframe.Evaluator(problem)
        rng = np.random.default_rng(m * n)
        X = rng.uniform(-1, 1, (m, n))
        X[-1] = 1.0
        f = ev.batch(X)
        search(ev, X, f, rng, 0.2, 4, all_points)
        results.append((X, f, ev.nfev, rng.random()))
    (X, f, nfev, after), (X_ref, f_ref, nfev_ref, after_ref) = results
    np.testing.assert_array_equal(X, X_ref)
    np.testing.assert_array_equal(f, f_ref)
    assert nfev == nfev_ref > m and after == after_ref  # the same evaluations and draws
