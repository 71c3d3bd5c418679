"""Tests of the Hedar suite (optframe.problems.hedar): optima, gradients, vectorisation,
dimension rules, errors, the registry and the project's copy of the facts."""

from __future__ import annotations

import json
import math
import pickle
import zlib
from pathlib import Path

import numpy as np
import pytest

import optframe
from optframe.errors import OutOfBoundsError, ShapeError
from optframe.problems.hedar import CLASSES, FAMILY, HedarProblem, load_facts
from optframe.problems.hedar import _trig as trig
from optframe.problems.hedar._base import ipow_
from optframe.registry import factory_parameters, problems

FACTS = load_facts()["functions"]
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "hedar_suite.json"

#: Every (id, n) with an optimum in the data file.
TABULATED = [(hid, e["n"]) for hid, info in FACTS.items() for e in info["optima"]]
#: Dimensions not in the data file, where the optimum comes from the closed form.
UNTABULATED = {
    "ackley": 3,
    "dixon_price": 7,
    "griewank": 7,
    "levy": 3,
    "perm": 5,
    "perm0": 3,
    "powell": 12,
    "rastrigin": 7,
    "rosenbrock": 3,
    "schwefel": 7,
    "sphere": 1,
    "sum_squares": 7,
    "trid": 5,
    "zakharov": 7,
}
CLOSED_FORM = [(hid, n) for hid, n in UNTABULATED.items()]
CASES = TABULATED + CLOSED_FORM


def case_id(case: tuple[str, int]) -> str:
    return f"{case[0]}-{case[1]}"


def make(hid: str, n: int) -> HedarProblem:
    return FAMILY[hid](n=n)


def uniform(problem: HedarProblem, k: int, seed: int, margin: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(problem.lower + margin, problem.upper - margin, size=(k, problem.n))


def close_to(values: np.ndarray, target: float, tol: float = 1e-10) -> np.ndarray:
    """``|values - target| <= tol`` absolutely or relatively, whichever is looser."""
    return np.abs(values - target) <= tol * max(1.0, abs(target))


# ------------------------------------------------------------------------- registry
def test_registry_lists_all_33_hedar_names():
    names = {n for n in problems.names() if n.startswith("hedar:")}
    assert len(FACTS) == 33
    assert names == {f"hedar:{hid}" for hid in FACTS}
    assert set(FAMILY) == set(CLASSES) == set(FACTS)


def test_make_problem_michalewicz_5():
    p = optframe.make_problem("hedar:michalewicz(n=5)")
    assert p.name == "hedar:michalewicz(n=5)" and p.n == 5
    assert p.f_star == -4.687658179088146
    np.testing.assert_array_equal(p.lower, 0.0)
    np.testing.assert_array_equal(p.upper, math.pi)
    assert p.has_gradient and p.hedar_id == "michalewicz" and p.in_paper


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_name_is_a_spec_that_rebuilds_the_problem(case):
    p = make(*case)
    q = optframe.make_problem(p.name)
    assert (q.name, q.n, q.f_star) == (p.name, p.n, p.f_star)
    np.testing.assert_array_equal(q.lower, p.lower)


def test_factories_show_their_default_dimension():
    params = {hid: factory_parameters(f) for hid, f in FAMILY.items()}
    assert params["sphere"] == [{"name": "n", "default": 30}]
    assert params["booth"] == [{"name": "n", "default": 2}]
    assert all(FAMILY[hid].__doc__.startswith("Hedar ") for hid in FAMILY)


@pytest.mark.parametrize(
    "hid, n",
    [
        ("sphere", 30),
        ("sum_squares", 20),
        ("dixon_price", 25),
        ("powell", 24),
        ("trid", 10),
        ("perm", 4),
        ("perm0", 4),
        ("michalewicz", 2),
        ("ackley", 2),
        ("shekel10", 4),
        ("hartmann6", 6),
    ],
)
def test_default_dimension_is_hedars(hid, n):
    assert FAMILY[hid]().n == n


# ------------------------------------------------------------------------- optima
@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_value_at_every_minimiser_is_f_star(case):
    p = make(*case)
    assert p.f_star is not None and p.x_star is not None
    assert close_to(p.evaluate(p.x_star), p.f_star).all()
    assert ((p.x_star >= p.lower) & (p.x_star <= p.upper)).all()


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_no_random_point_beats_f_star(case):
    p = make(*case)
    values = p.evaluate(uniform(p, 20_000, seed=zlib.crc32(case_id(case).encode())))
    assert values.min() >= p.f_star - 1e-12 * max(1.0, abs(p.f_star))


@pytest.mark.parametrize("case", TABULATED, ids=case_id)
def test_closed_form_agrees_with_data(case):
    p = make(*case)
    f_star, x_star = p.closed_form_optimum(p.n)
    if f_star is None:
        assert not p.variable_dimension or p.hedar_id == "michalewicz"
        return
    assert f_star == pytest.approx(p.f_star, rel=1e-13, abs=1e-15)
    np.testing.assert_allclose(np.asarray(x_star, dtype=float), p.x_star, rtol=1e-13, atol=1e-15)


def test_exact_optima_not_rounded():
    assert FAMILY["hump"]().f_star == pytest.approx(4.651012e-8, rel=1e-6)
    assert FAMILY["trid"](n=10).f_star == -210.0 and FAMILY["trid"](n=6).f_star == -50.0
    assert FAMILY["trid"](n=10).f_star_hedar_page == "-200 [sic]"
    assert FAMILY["goldstein_price"]().f_star == 3.0
    for n in (2, 5, 7, 10):
        assert FAMILY["schwefel"](n=n).f_star == pytest.approx(n * (418.9829 - 418.98288727243374), rel=1e-9)
    assert FAMILY["trid"](n=5).f_star == -5 * 9 * 4 / 6
    assert FAMILY["michalewicz"](n=3).f_star is None and FAMILY["michalewicz"](n=3).x_star is None
    assert FAMILY["michalewicz"](n=3).optimum_source is None


def test_hedar_constants_win():
    assert FAMILY["hartmann3"]().constants["P"][3, 0] == 0.03815
    assert FAMILY["perm"]().constants["beta"] == 0.5
    assert FAMILY["perm0"]().constants["beta"] == 10.0
    np.testing.assert_array_equal(FAMILY["power_sum"]().constants["b"], [8, 18, 44, 114])
    np.testing.assert_array_equal(FAMILY["shekel10"]().constants["A"][9], [7, 3.6, 7, 3.6])
    assert FAMILY["hump"]().constants["shift"] == 1.0316285
    # Levy is Hedar's form: sin^2(pi z_i + 1) in the sum, so f(x) at x = 1 + 4e_1 is known.
    x = np.array([5.0, 1.0])  # z = (2, 1)
    expected = math.sin(2 * math.pi) ** 2 + 1.0 * (1 + 10 * math.sin(2 * math.pi + 1) ** 2)
    assert FAMILY["levy"](n=2).evaluate(x) == pytest.approx(expected, rel=1e-14)
    assert FAMILY["power_sum"]().evaluate([1.0, 2.0, 3.0, 4.0]) == 60884.0


# ------------------------------------------------------------------------- gradients
FD_STEP = 1e-4


def central_differences(p: HedarProblem, X: np.ndarray, h: float = FD_STEP) -> np.ndarray:
    """Fourth-order central differences, all points and directions in one vectorised call.

    (f(x-2h) - 8f(x-h) + 8f(x+h) - f(x+2h)) / 12h has error O(h^4), so one absolute step
    h = 1e-4 resolves even Michalewicz's narrow ridges (width ~ 0.01) far below 1e-6.
    """
    k, n = X.shape
    E = h * np.eye(n)
    P = np.stack([X[:, None, :] + s * E for s in (2.0, 1.0, -1.0, -2.0)], axis=1)  # (k, 4, n, n)
    F = p.evaluate(P.reshape(-1, n)).reshape(k, 4, n)
    return (-F[:, 0] + 8.0 * F[:, 1] - 8.0 * F[:, 2] + F[:, 3]) / (12.0 * h)


def smooth_rows(p: HedarProblem, X: np.ndarray) -> np.ndarray:
    """Rows whose stencil stays clear of the points where the gradient is not smooth."""
    if p.hedar_id == "ackley":  # cone at x = 0
        return np.linalg.norm(X, axis=1) > 1e-2
    if p.hedar_id == "schwefel":  # gradient not Lipschitz at x_i = 0
        return (np.abs(X) > 1e-2).all(axis=1)
    return np.ones(X.shape[0], dtype=bool)


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_gradient_matches_central_differences(case):
    p = make(*case)
    X = uniform(p, 100, seed=7, margin=2 * FD_STEP)
    X = X[smooth_rows(p, X)]
    assert X.shape[0] >= 95
    G, D = p.gradient(X), central_differences(p, X)
    # Relative error in the max norm, with a floor for the rounding noise of the differences
    # (about eps |f| / h), which matters only where the gradient is tiny.
    scale = np.abs(G).max(axis=1)
    noise = 100 * np.finfo(float).eps * (np.abs(p.evaluate(X)) + 1.0) / FD_STEP
    err = np.abs(G - D).max(axis=1)
    assert (err <= 1e-6 * scale + noise).all(), f"worst relative error {np.max(err / np.maximum(scale, 1e-300)):.2e}"


def test_gradient_at_documented_points():
    # Ackley has no gradient at 0; the returned subgradient is 0.
    np.testing.assert_array_equal(FAMILY["ackley"](n=3).gradient(np.zeros(3)), 0.0)
    assert not FAMILY["ackley"]().smooth and "x = 0" in FAMILY["ackley"]().gradient_note
    # Schwefel's gradient exists at x_i = 0 (and is 0 there): x sin(sqrt|x|) / x -> 0.
    g = FAMILY["schwefel"](n=2).gradient(np.array([0.0, 100.0]))
    assert g[0] == 0.0 and np.isfinite(g).all()
    # Michalewicz at x = 0 (s = 0 exactly): finite, no 0/0.
    assert np.isfinite(FAMILY["michalewicz"](n=4).gradient(np.zeros(4))).all()


@pytest.mark.parametrize("case", TABULATED, ids=case_id)
def test_gradient_vanishes_at_smooth_minimisers(case):
    p = make(*case)
    if p.hedar_id == "ackley":
        return  # x* = 0 is the cone's tip
    G = p.gradient(p.x_star)
    scale = max(1.0, np.abs(p.gradient(uniform(p, 20, seed=1))).max())  # Easom's is ~0 off-centre
    assert np.abs(G).max() <= 1e-6 * scale


# ------------------------------------------------------------------------- vectorisation
@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_vectorised_call_equals_row_by_row(case):
    # Bitwise equal: every row goes through the same elementwise and einsum code whatever the
    # batch size (no BLAS matrix products, whose kernels depend on the shape).
    p = make(*case)
    X = uniform(p, 200, seed=3)
    rows_f = np.array([p.evaluate(x) for x in X])
    rows_g = np.array([p.gradient(x) for x in X])
    np.testing.assert_array_equal(p.evaluate(X), rows_f)
    np.testing.assert_array_equal(p.gradient(X), rows_g)
    f, G = p.value_and_gradient(X)
    np.testing.assert_array_equal(f, rows_f)
    np.testing.assert_array_equal(G, rows_g)
    assert isinstance(p.evaluate(X[0]), float) and p.evaluate(X[:0]).shape == (0,)


@pytest.mark.parametrize(
    "kernel, reference",
    [
        (trig.sin_, np.sin),
        (trig.cos_, np.cos),
        (trig.sin_squared_, lambda t: np.sin(t) ** 2),
        (trig.one_minus_cos_, lambda t: 1.0 - np.cos(t)),
        (lambda t: trig.sin_cos_(t)[0], np.sin),
        (lambda t: trig.sin_cos_(t)[1], np.cos),
    ],
)
def test_tangent_kernels_match_numpy(kernel, reference):
    theta = np.concatenate(
        [
            np.random.default_rng(5).uniform(-1e4, 1e4, 20_000),
            np.random.default_rng(6).uniform(-4.0, 4.0, 20_000),
            np.pi * np.arange(-8, 9) / 4.0,
            [0.0, 1e-300, -1e-12],
        ]
    )
    np.testing.assert_allclose(kernel(theta.copy()), reference(theta), rtol=0, atol=5e-16)
    assert kernel(np.zeros(3)).tolist() == reference(np.zeros(3)).tolist()  # exact at 0
    tiny = np.array([1e-20, -3e-9])
    np.testing.assert_allclose(trig.sin_(tiny.copy()), tiny, rtol=1e-15)  # relative accuracy near 0


def test_integer_power_in_place():
    a = np.random.default_rng(0).uniform(-2, 2, 50)
    for m in range(0, 12):
        np.testing.assert_allclose(ipow_(a.copy(), m), a**m, rtol=4e-15)


# ------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "hid, n, words",
    [
        ("booth", 3, ["n = 2", "n = 3"]),
        ("hartmann6", 3, ["n = 6", "n = 3"]),
        ("power_sum", 5, ["n = 4", "n = 5"]),
        ("powell", 6, ["multiple of 4", "n = 6"]),
        ("powell", 0, ["multiple of 4", "n = 0"]),
        ("levy", 1, ["n >= 2", "n = 1"]),
        ("rosenbrock", 1, ["n >= 2", "n = 1"]),
        ("sphere", 0, ["n >= 1", "n = 0"]),
        ("trid", 2.5, ["integer", "2.5"]),
        ("sphere", True, ["integer", "True"]),
    ],
)
def test_bad_dimension_is_a_clear_value_error(hid, n, words):
    with pytest.raises(ValueError) as info:
        FAMILY[hid](n=n)
    assert all(w in str(info.value) for w in words) and f"hedar:{hid}" in str(info.value)


def test_bad_dimension_through_make_problem():
    with pytest.raises(ValueError, match="multiple of 4.*n = 6"):
        optframe.make_problem("hedar:powell(n=6)")
    with pytest.raises(ValueError, match="only for n = 2"):
        optframe.make_problem("hedar:booth(n=5)")


def test_wrong_shape_raises_shape_error():
    p = FAMILY["branin"]()
    for bad in (np.zeros(3), np.zeros((4, 3)), np.zeros((2, 2, 2))):
        with pytest.raises(ShapeError, match="hedar:branin"):
            p.evaluate(bad)
        with pytest.raises(ShapeError):
            p.gradient(bad)


def test_evaluator_refuses_points_outside_the_domain():
    p = FAMILY["branin"]()  # x1 in [-5, 10], x2 in [0, 15]
    ev = optframe.Evaluator(p)
    with pytest.raises(OutOfBoundsError, match=r"variable 1 .* not in \[0\.0, 15\.0\]"):
        ev(np.array([0.0, -0.5]))
    with pytest.raises(OutOfBoundsError):
        ev.batch(np.array([[0.0, 1.0], [11.0, 1.0]]))
    with pytest.raises(OutOfBoundsError):
        ev.grad(np.array([-6.0, 1.0]))
    assert ev.nfev == 0
    trid = FAMILY["trid"](n=6)  # domain [-36, 36]^6 depends on n
    with pytest.raises(OutOfBoundsError):
        optframe.Evaluator(trid)(np.full(6, 37.0))
    assert optframe.Evaluator(trid)(np.full(6, 36.0)) == trid.evaluate(np.full(6, 36.0))


# ------------------------------------------------------------------------- metadata, data
def test_metadata_for_reports():
    p = FAMILY["michalewicz"](n=5)
    d = p.describe()
    assert d["hedar_id"] == "michalewicz" and d["family"] == "steep" and d["in_paper"]
    assert d["tabulated_dims"] == [2, 5, 10] and d["optimum_source"] == "tabulated"
    assert p.paper_dims == (2, 5) and p.f_star_hedar_page == "-4.687658"
    assert FAMILY["trid"](n=5).optimum_source == "closed form"
    assert FAMILY["booth"]().name == "hedar:booth" and not FAMILY["booth"]().variable_dimension
    for hid in FACTS:
        q = FAMILY[hid]()
        assert (
            q.hedar_id == hid
            and q.spec == q.name
            and q.family in {"bowl", "plate", "valley", "steep", "multimodal", "polynomial", "kernel"}
        )


def test_domains():
    assert FAMILY["trid"](n=10).upper.tolist() == [100.0] * 10
    assert FAMILY["perm"](n=3).lower.tolist() == [-3.0] * 3
    assert FAMILY["power_sum"]().upper.tolist() == [4.0] * 4
    assert FAMILY["branin"]().lower.tolist() == [-5.0, 0.0]
    assert FAMILY["ackley"](n=2).upper.tolist() == [30.0, 30.0]


def test_problems_pickle():
    for hid in FACTS:
        p = FAMILY[hid]()
        q = pickle.loads(pickle.dumps(p))
        X = uniform(p, 5, seed=0)
        np.testing.assert_array_equal(q.evaluate(X), p.evaluate(X))


@pytest.mark.skipif(not SHARED.exists(), reason="research file ../shared/data/hedar_suite.json not present")
def test_project_facts_match_shared_research_file():
    shared = {f["id"]: f for f in json.loads(SHARED.read_text())["functions"]}
    assert set(shared) == set(FACTS)
    for hid, ours in FACTS.items():
        theirs = shared[hid]
        for key in ("dims", "domain", "constants", "hedar_page", "hedar_matlab", "hedar_name"):
            assert ours[key] == theirs[key], (hid, key)
        assert ours["title"] == theirs["name"]
        assert len(ours["optima"]) == len(theirs["optima"])
        for mine, ref in zip(ours["optima"], theirs["optima"], strict=True):
            for key in ("n", "f_star", "x_star", "f_star_hedar_page"):
                assert mine[key] == ref[key], (hid, mine["n"], key)
