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

import importlib.metadata
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import optframe
from optframe import testing
from optframe.extras import available
from optframe.problems.hedar import FAMILY as HEDAR
from optframe.registry import algorithms, problems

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
    "hedar:rosenbrock(n=3)",
    "hedar:michalewicz(n=5)",
    "hedar:trid(n=6)",
    "hedar:zakharov(n=7)",
]
#: Inverse kinematics (residuals and their Jacobian too).
#: ``ik:urdf`` needs a file: it is checked on the URDF fixture that uses every joint kind.
_URDF_FIXTURE = Path(__file__).parent / "fixtures" / "odd_arm.urdf"
IK_CASES = [n for n in problems.names() if n.startswith("ik:") and n != "ik:urdf"] + [
    "ik:puma560(position_only=True)",
    f"ik:urdf(file={str(_URDF_FIXTURE)!r}, tip='tcp')",
]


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
        return (X**2).sum(axis=1)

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
def _readme_package() -> tuple[dict[str, str], str, str]:
    """The README plugin section's files (``# mypackage/<file>.py`` blocks), its TOML, and the
    package's own tests (the block that imports :mod:`optframe.testing`)."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Adding an algorithm or a problem from your own package", 1)[1].split("\n## ", 1)[0]
    files = {m.group(1): m.group(0) for m in re.finditer(r"(?ms)^# mypackage/(\w+\.py)\n.*?(?=^```)", section)}
    toml = re.search(r"(?s)```toml\n(.*?)```", section)
    tests = re.search(r"(?s)```python\n((?:(?!```).)*?from optframe\.testing import .*?)```", section)
    assert files and toml and tests, "the README's plugin section lost its example"
    return files, toml.group(1), tests.group(1)


# The README shows only the entry points of mypackage's pyproject.toml; this is the rest.
_PYPROJECT_HEAD = """[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "mypackage"
version = "0.1"
dependencies = ["optframe"]

"""


def _build_backend_is_here() -> bool:
    """Whether this environment can build a wheel without fetching setuptools (>= 70.1 builds
    wheels itself; older ones need the ``wheel`` package)."""
    try:
        import setuptools
    except ImportError:
        return False
    major, minor = (int(v) for v in setuptools.__version__.split(".")[:2])
    return (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None


@pytest.fixture(scope="module")
def readme_package(tmp_path_factory):
    """The README's example as a separate distribution: its source tree written to a temporary
    directory and installed from there by pip (into a target directory put on ``sys.path``),
    so its entry points come from the dist-info pip wrote. Yields (target, tests file)."""
    files, toml, tests = _readme_package()
    root = tmp_path_factory.mktemp("readme_plugin")
    src = root / "src"
    (src / "mypackage").mkdir(parents=True)
    (src / "pyproject.toml").write_text(_PYPROJECT_HEAD + toml)
    (src / "mypackage" / "__init__.py").write_text("")
    for name, code in files.items():
        (src / "mypackage" / name).write_text(code)
    (root / "tests").mkdir()
    (root / "tests" / "test_mypackage.py").write_text(tests)
    target = root / "site"
    # Without a local build backend pip fetches setuptools into an isolated build environment.
    isolation = ["--no-build-isolation"] if _build_backend_is_here() else []
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", *isolation, "--target", str(target), str(src)],
        capture_output=True,
        text=True,
    )
    assert pip.returncode == 0, f"pip could not install the README's package:\n{pip.stdout}\n{pip.stderr}"
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(target))
        algorithms.reload()
        problems.reload()
        yield target, root / "tests" / "test_mypackage.py"
    for name in [m for m in sys.modules if m == "mypackage" or m.startswith("mypackage.")]:
        del sys.modules[name]
    algorithms.reload()
    problems.reload()


def test_the_readme_plugin_package_is_installed_by_pip(readme_package):
    target, _ = readme_package
    dist = importlib.metadata.distribution("mypackage")
    assert Path(str(dist.locate_file(""))).resolve() == target.resolve()
    assert {ep.name for ep in dist.entry_points} == {"corner", "mine"}
    assert (dist.read_text("INSTALLER") or "").strip() == "pip"
    assert "mypackage" in algorithms.source("corner")


def test_the_readme_plugin_package_passes_the_kit(readme_package):
    testing.check_algorithm("corner")
    testing.check_algorithm("corner(corner=0.25)>bfgs")
    testing.check_problem("mine:plane(n=3)")
    res = optframe.minimize("mine:plane(n=3)", method="corner(corner=0.0)", max_evals=5)
    assert res.fun == 0.0 and res.success and res.method == "corner(corner=0.0)"
    assert res.stop_reason == "corner_tried" and res.message.startswith("the corner was evaluated")


def test_the_readme_plugin_package_tests_pass_on_their_own(readme_package):
    # The package's own test file (the README's), in a fresh interpreter that sees optframe
    # and the installed package only: what the plugin author's CI runs.
    target, tests = readme_package
    env = {**os.environ, "PYTHONPATH": str(target)}
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tests)],
        capture_output=True,
        text=True,
        cwd=tests.parent,
        env=env,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    from optframe.testing import ALGORITHM_CHECKS

    # the two whole-kit tests and one test per algorithm check (the parametrised example)
    assert f"{2 + len(ALGORITHM_CHECKS)} passed" in run.stdout, run.stdout
