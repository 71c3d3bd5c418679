"""The conformance suite: every registered algorithm (and alias) and every Hedar problem obey
the contracts, checked by the shipped kit :mod:`optframe.testing` (the one a third-party
package runs on its own plugins, as the README's example package does below).

Algorithms are parametrised over the registry, so every new plugin is checked automatically:
every evaluated point lies inside the bounds; the budget is never exceeded, counted
independently of the evaluator by wrapping the user's function; nfev/njev equal that count;
the same seed gives the identical result and different seeds differ for stochastic
algorithms; ``success`` agrees with the known optimum. Problems: the gradient against central
differences, ``f(x_star) = f_star``, batch = row by row.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

import optframe
from optframe import testing
from optframe.extras import available
from optframe.problems.hedar import FAMILY as HEDAR
from optframe.registry import algorithms, problems

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
NAMES = algorithms.names()


@pytest.mark.parametrize("check", list(testing.ALGORITHM_CHECKS))
@pytest.mark.parametrize("name", NAMES)
def test_algorithm_conforms(name, check):
    # A plugin whose optional package (an extra, e.g. pycma for ``cma``) is missing is skipped.
    missing = [m for m in getattr(algorithms.get(name), "requires", ()) if not available(m)]
    if missing:
        pytest.skip(f"{name} needs {', '.join(missing)}")
    testing.ALGORITHM_CHECKS[check](name)


#: Hedar problems at their default dimension, plus a few at other dimensions.
HEDAR_CASES = [f"hedar:{hid}" for hid in sorted(HEDAR)] + [
    "hedar:rosenbrock(n=3)", "hedar:michalewicz(n=5)", "hedar:trid(n=6)", "hedar:zakharov(n=7)"]
#: Inverse kinematics (residuals and their Jacobian too).
#: ``ik:urdf`` needs a file: it is checked on the URDF fixture that uses every joint kind.
_URDF_FIXTURE = Path(__file__).parent / "fixtures" / "odd_arm.urdf"
IK_CASES = [n for n in problems.names() if n.startswith("ik:") and n != "ik:urdf"] + [
    "ik:puma560(position_only=True)", f"ik:urdf(file={str(_URDF_FIXTURE)!r}, tip='tcp')"]


@pytest.mark.parametrize("spec", HEDAR_CASES + IK_CASES)
def test_problem_conforms(spec):
    testing.check_problem(spec)


# --------------------------------------------------------------------- the kit fails when it should
class _Leaky(optframe.Algorithm[optframe.Params]):
    """Evaluates outside the box behind the evaluator's back (a broken plugin)."""

    name = "leaky"
    stochastic = False

    def run(self, evaluator, start, rng, stopping):
        evaluator.problem.evaluate(evaluator.upper)  # uncounted: the kit's own count sees it
        evaluator(evaluator.lower)
        return optframe.Outcome("converged")


class _Seedless(optframe.Algorithm[optframe.Params]):
    """Claims to be stochastic but ignores its generator."""

    name = "seedless"

    def run(self, evaluator, start, rng, stopping):
        evaluator(0.5 * (evaluator.lower + evaluator.upper))
        return optframe.Outcome("converged")


class _BadGradient(optframe.Problem):
    def __init__(self):
        super().__init__(-1.0, 1.0, n=2, name="bad-gradient", f_star=0.0, x_star=np.zeros(2))

    def _evaluate(self, X):
        return (X ** 2).sum(axis=1)

    def _gradient(self, X):
        return 2.0 * X + 1e-3  # off by a constant


def test_the_kit_catches_broken_plugins():
    with pytest.raises(AssertionError, match="leaky.*nfev = 1, but the function saw 2 points"):
        testing.check_bounds_and_budget(_Leaky())
    with pytest.raises(AssertionError, match="seedless is marked stochastic but ignores its seed"):
        testing.check_seed_sensitivity(_Seedless)
    with pytest.raises(AssertionError, match="bad-gradient: the gradient differs from central differences"):
        testing.check_gradient(_BadGradient())
    with pytest.raises(AssertionError, match=r"bad-gradient: f\(x_star\)"):
        p = _BadGradient()
        p.f_star = -1.0
        testing.check_optimum(p)


# --------------------------------------------------------------------- the README's plugin package
def _readme_package() -> tuple[dict[str, str], str]:
    """The README plugin section's files (``# mypackage/<file>.py`` blocks) and its TOML."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Adding an algorithm or a problem from your own package", 1)[1].split("\n## ", 1)[0]
    files = {m.group(1): m.group(0) for m in re.finditer(r"(?ms)^# mypackage/(\w+\.py)\n.*?(?=^```)", section)}
    toml = re.search(r"(?s)```toml\n(.*?)```", section)
    assert files and toml, "the README's plugin section lost its example"
    return files, toml.group(1)


@pytest.fixture
def readme_package(tmp_path, monkeypatch):
    """The README's example written as a separate installed distribution (a dist-info with its
    entry points on sys.path, as pip would leave it), removed again afterwards."""
    files, toml = _readme_package()
    pkg = tmp_path / "mypackage"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name, code in files.items():
        (pkg / name).write_text(code)
    info = tmp_path / "mypackage-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mypackage\nVersion: 0.1\n")
    groups = tomllib.loads(toml)["project"]["entry-points"]
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) for group, eps in groups.items()))
    monkeypatch.syspath_prepend(str(tmp_path))
    algorithms.reload()
    problems.reload()
    yield groups
    monkeypatch.undo()
    for name in [m for m in sys.modules if m == "mypackage" or m.startswith("mypackage.")]:
        del sys.modules[name]
    algorithms.reload()
    problems.reload()


def test_the_readme_plugin_package_passes_the_kit(readme_package):
    assert "mypackage" in algorithms.source("corner")
    testing.check_algorithm("corner")
    testing.check_algorithm("corner(corner=0.25)>bfgs")
    testing.check_problem("mine:plane(n=3)")
    res = optframe.minimize("mine:plane(n=3)", method="corner(corner=0.0)", max_evals=5)
    assert res.fun == 0.0 and res.success and res.method == "corner(corner=0.0)"
    assert res.stop_reason == "corner_tried" and res.message.startswith("the corner was evaluated")
