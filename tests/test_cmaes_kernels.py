"""The compiled CMA-ES kernels (one generation, Hansen's tutorial Eqs. 38-47) against the numpy
transcription in cmaes_reference.py: random states to tight tolerance, and the edge cases (no
repair, flat values with ties, infinite values, h_sigma's stall, active weights, an indefinite
covariance, one dimension, the termination tests)."""

from __future__ import annotations

import numpy as np
import pytest

from optframe.algorithms import _cmaes_kernels as K

import cmaes_reference as ref

RTOL = 1e-12


def assert_close(actual, expected):
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * scale)


def spd(rng, n, condition=1e3):
    """A random symmetric positive definite matrix with the given condition number."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q * np.geomspace(1.0, condition, n)) @ Q.T


def state(rng, n, lam):
    C = spd(rng, n)
    _, BD, invsqrtC, _, _ = ref.decompose(C)
    lower = rng.uniform(-5, 0, n)
    width = rng.uniform(0.5, 10, n)
    return dict(
        C=C,
        BD=BD,
        invsqrtC=invsqrtC,
        mean=rng.random(n),
        lower=lower,
        width=width,
        upper=lower + width,
        Z=rng.standard_normal((lam, n)),
        ps=rng.normal(size=n),
        pc=rng.normal(size=n),
    )


def kernel_sample(s, sigma):
    lam, n = s["Z"].shape
    Y, X, d2 = np.empty((lam, n)), np.empty((lam, n)), np.empty(lam)
    repaired = K.sample(s["Z"], s["BD"], sigma, s["mean"], s["width"], s["lower"], s["upper"], Y, X, d2)
    return Y, X, d2, repaired


@pytest.mark.parametrize("n, lam", [(1, 4), (2, 6), (5, 8), (10, 10), (30, 14), (10, 40)])
@pytest.mark.parametrize("sigma", [0.01, 0.3, 2.0])
def test_sampling_and_repair_match_the_reference(n, lam, sigma):
    s = state(np.random.default_rng(n * 100 + lam), n, lam)
    Y, X, d2, repaired = kernel_sample(s, sigma)
    rY, rX, rd2, rrepaired = ref.sample(s["Z"], s["BD"], sigma, s["mean"], s["width"], s["lower"], s["upper"])
    assert_close(Y, rY)
    assert_close(X, rX)
    assert_close(d2, rd2)
    assert repaired == rrepaired
    assert np.all((X >= s["lower"]) & (X <= s["upper"]))


def test_a_small_step_inside_the_cube_is_not_repaired_and_a_large_one_is():
    s = state(np.random.default_rng(1), 4, 6)
    s["mean"][:] = 0.5
    assert not kernel_sample(s, 1e-6)[3]
    assert kernel_sample(s, 10.0)[3]


@pytest.mark.parametrize("repaired", [False, True])
@pytest.mark.parametrize("seed", range(5))
def test_ranking_matches_lexsort(repaired, seed):
    rng = np.random.default_rng(seed)
    lam = 12
    f = rng.normal(size=lam)
    d2 = np.where(rng.random(lam) < 0.5, 0.0, rng.random(lam)) if repaired else np.zeros(lam)
    np.testing.assert_array_equal(K.rank(f, d2, 0.3, repaired), ref.rank(f, d2, 0.3, repaired))


@pytest.mark.parametrize("seed", range(5))
def test_flat_and_infinite_values_rank_by_distance_within_ties(seed):
    rng = np.random.default_rng(seed)
    lam = 15
    f = rng.choice([1.0, 2.0, np.inf], size=lam)  # a plateau, with points the policy made +inf
    d2 = rng.choice([0.0, 0.5, 0.25, 1.0], size=lam)
    d2[0] = 0.7
    order = K.rank(f, d2, 0.2, True)
    np.testing.assert_array_equal(order, ref.rank(f, d2, 0.2, True))
    f_all_inf = np.full(lam, np.inf)
    np.testing.assert_array_equal(K.rank(f_all_inf, d2, 0.2, True), ref.rank(f_all_inf, d2, 0.2, True))
    np.testing.assert_array_equal(K.rank(f, np.zeros(lam), 0.2, False), np.argsort(f, kind="stable"))


def weights(mu):
    w = np.log((2 * mu + 1) / 2) - np.log(np.arange(1, mu + 1))
    return w / w.sum()


@pytest.mark.parametrize("hsig_limit", [1e9, 0.0])  # h_sigma = 1 (the path moves) and 0 (it stalls)
@pytest.mark.parametrize("n, lam", [(1, 4), (5, 8), (10, 10), (20, 30)])
def test_mean_and_path_updates_match_the_reference(n, lam, hsig_limit):
    rng = np.random.default_rng(n + lam)
    s = state(rng, n, lam)
    Y = rng.normal(size=(lam, n))
    order = rng.permutation(lam)
    w = weights(lam // 2)
    args = (0.4, 0.3, 1.7, 0.2, 1.5, 0.9)
    expected = ref.update_mean_and_paths(Y, order, w, s["mean"], s["ps"], s["pc"], s["invsqrtC"], *args, hsig_limit)
    mean, ps, pc = s["mean"].copy(), s["ps"].copy(), s["pc"].copy()
    norm, hsig = K.update_mean_and_paths(Y, order, w, mean, ps, pc, s["invsqrtC"], *args, hsig_limit)
    for actual, exp in zip((mean, ps, pc, norm), expected[:4], strict=True):
        assert_close(actual, exp)
    assert hsig == expected[4] == (hsig_limit > 1)


@pytest.mark.parametrize("active", [False, True])
@pytest.mark.parametrize("n, lam", [(1, 4), (5, 8), (10, 10), (20, 30)])
def test_covariance_update_matches_the_reference_and_stays_symmetric(n, lam, active):
    rng = np.random.default_rng(3 * n + lam)
    s = state(rng, n, lam)
    Y = rng.normal(size=(lam, n))
    order = rng.permutation(lam)
    mu = lam // 2
    k = lam if active else mu
    mw = np.empty(k + 1)
    mw[:mu] = 0.05 * weights(mu)
    mw[k] = 0.02
    w_neg = -rng.random(lam - mu) / lam if active else np.empty(0)
    expected = ref.update_covariance(s["C"], Y, order, mw, s["pc"], s["invsqrtC"], 0.93, 0.05 * n, w_neg)
    C = s["C"].copy()
    K.update_covariance(C, Y, order, mw, s["pc"], s["invsqrtC"], 0.93, 0.05 * n, w_neg)
    assert_close(C, expected)
    np.testing.assert_array_equal(C, C.T)


@pytest.mark.parametrize("n", [1, 2, 6, 12])
@pytest.mark.parametrize("indefinite", [False, True])
def test_decomposition_matches_the_reference(n, indefinite):
    rng = np.random.default_rng(n)
    C = spd(rng, n, 1e6)
    if indefinite:  # what rounding or an active update can leave between decompositions
        eig, B = np.linalg.eigh(C)
        eig[0] = -1e-3
        C = (B * eig) @ B.T
        C = (C + C.T) / 2
    rC, rBD, rinv, rdmax, rcond = ref.decompose(C)
    C_k, BD, inv = C.copy(), np.empty((n, n)), np.empty((n, n))
    dmax, cond = K.decompose(C_k, BD, inv)
    assert_close(C_k, rC)
    assert_close(BD @ BD.T, rBD @ rBD.T)  # eigenvectors are defined up to sign: compare B D^2 B^T
    assert_close(inv, rinv)
    np.testing.assert_allclose([dmax, cond], [rdmax, rcond], rtol=1e-9)
    if not indefinite:  # C^{-1/2} C C^{-1/2} = I, to the condition number times the rounding
        np.testing.assert_allclose(inv @ C_k @ inv, np.eye(n), atol=1e-8)


def test_coordinate_tests_match_the_reference():
    rng = np.random.default_rng(7)
    n = 6
    s = state(rng, n, 8)
    cases = [
        (s["mean"], 0.3, s["C"], s["pc"]),  # nothing holds
        (s["mean"], 1e-14, s["C"], s["pc"] * 1e-3),  # tolx
        (np.full(n, 1e17), 1e-3, s["C"], s["pc"]),  # neither the axis nor a coordinate moves the mean
        (np.r_[1e17, np.zeros(n - 1)], 1e-3, s["C"], s["pc"]),
    ]  # one coordinate stuck
    results = []
    for mean, sigma, C, pc in cases:
        for axis in range(n):
            got = K.coordinate_tests(mean, sigma, C, pc, s["BD"], axis, 1e-11)
            assert got == ref.coordinate_tests(mean, sigma, C, pc, s["BD"], axis, 1e-11)
            results.append(got)
    assert {(False, 0), (True, 0), (False, 1), (False, 2)} <= set(results)
