"""The README's quick-start claim for the default method: 10-D Rastrigin and 30-D Rosenbrock
reach f < 1e-6 within 100,000 evaluations on 5 of 5 seeds."""

from __future__ import annotations

import pathlib

import pytest

import optframe

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
SNIPPET = """for problem in ("hedar:rastrigin(n=10)", "hedar:rosenbrock(n=30)"):
    res = optframe.minimize(problem, seed=0, max_evals=100_000, target=1e-6)"""


def test_the_readme_shows_the_claim():
    assert SNIPPET in README.read_text()


@pytest.mark.parametrize("problem", ["hedar:rastrigin(n=10)", "hedar:rosenbrock(n=30)"])
@pytest.mark.parametrize("seed", range(5))
def test_default_reaches_1e_6_within_100k(problem, seed):
    res = optframe.minimize(problem, seed=seed, max_evals=100_000, target=1e-6)
    assert res.method == "auto" and res.fun < 1e-6 and res.nfev <= 100_000


@pytest.mark.parametrize("problem", ["hedar:rastrigin(n=10)", "hedar:rosenbrock(n=30)"])
@pytest.mark.parametrize("seed", range(5))
def test_without_the_centre_start_too(problem, seed):
    # Rastrigin's minimiser is the box centre, where auto's first descent starts (1 evaluation):
    # the claim must not rest on that, so it holds with the first descent off as well
    res = optframe.minimize(problem, method="auto(first=False)", seed=seed, max_evals=100_000, target=1e-6)
    assert res.fun < 1e-6 and res.nfev <= 100_000
