"""The kernel stands alone: ``import optframe`` and a ``minimize`` run load neither wing (the study
engine, the IK toolkit) nor any package of an extra ([studies], [peers], [dask], [plot], ...).
Checked in a fresh interpreter, so that no other test's imports hide a leak.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

EXTRAS = ("pandas", "tqdm", "tabulate", "threadpoolctl", "cma", "dask", "distributed", "matplotlib", "pyarrow")
WINGS = ("optframe.studies", "optframe.ik")

PROBE = """
import json, sys
import optframe
steps = {"import": sorted(sys.modules)}
optframe.minimize(lambda x: float((x ** 2).sum()), [(-1, 2)] * 3, seed=0, max_evals=400)
optframe.minimize("hedar:rastrigin(n=2)", method="em>bfgs", seed=0, max_evals=300)
steps["minimize"] = sorted(sys.modules)
print(json.dumps(steps))
"""


@pytest.fixture(scope="module")
def loaded():
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, timeout=120)
    return json.loads(done.stdout.splitlines()[-1])


def test_import_and_minimize_load_no_wing_and_no_extra(loaded):
    for step, modules in loaded.items():
        tops = {m.split(".")[0] for m in modules}
        assert not tops & set(EXTRAS), f"{step} loads {sorted(tops & set(EXTRAS))}"
        wings = [m for m in modules if m.startswith(WINGS)]
        assert not wings, f"{step} loads the wings: {wings}"


def test_the_probe_sees_a_module_the_run_loads(loaded):
    # the probe is no test that cannot fail: the run does load optframe's evaluator and numpy
    modules = loaded["minimize"]
    assert "optframe.evaluator" in modules and "numpy" in modules


MISSING = """
import sys
sys.modules["pandas"] = None  # what Python does for a module it cannot import
from optframe.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_without_the_studies_extra_the_study_command_names_the_pip_command():
    def run(*args):
        return subprocess.run([sys.executable, "-c", MISSING, *args], capture_output=True, text=True, timeout=120)

    study = run("study", "run", "studies/paper.toml")
    assert study.returncode == 2
    assert study.stderr.strip().endswith('pip install "optframe[studies]"') and "Traceback" not in study.stderr
    listing = run("list", "problems")  # every other command works, with no warning
    assert listing.returncode == 0 and listing.stderr == "" and "hedar:booth" in listing.stdout


# ---------------------------------------------------------------------- who imports whom
ROOT = Path(__file__).resolve().parents[1]
#: folder -> the optframe packages its modules must not import (the kernel knows no plugin or
#: wing; a wing knows no other wing: studies reach problems and algorithms through the registry)
FORBIDDEN = {
    "optframe": ("optframe.studies", "optframe.ik", "optframe.algorithms", "optframe.problems"),
    "studies": ("optframe.ik", "optframe.algorithms", "optframe.problems"),
    "ik": ("optframe.studies", "optframe.algorithms", "optframe.problems"),
    "algorithms": ("optframe.studies", "optframe.ik"),
    # (problems/ik.py, the old import path of the IK toolkit, re-exports optframe.ik on purpose)
    "problems": ("optframe.studies", "optframe.algorithms"),
}
#: Scripts are applications of the whole project, not part of a layer.
SCRIPTS = ROOT / "studies" / "scripts"


def imported_modules(path: Path) -> set[str]:
    """Every absolute module name ``path`` imports (``from . import`` and relatives excluded)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("folder", sorted(FORBIDDEN))
def test_no_folder_imports_what_its_layer_may_not(folder):
    bad = {
        f"{path.relative_to(ROOT)} imports {name}"
        for path in (ROOT / folder).rglob("*.py")
        if SCRIPTS not in path.parents
        for name in imported_modules(path)
        if name.startswith(FORBIDDEN[folder])
    }
    assert not bad, sorted(bad)


def test_the_import_reader_sees_imports():
    # the reader itself can fail: it finds absolute imports of both forms, not relative ones
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.py"
        path.write_text("import optframe.ik.arm\nfrom optframe.studies import store\nfrom .x import y\n")
        assert imported_modules(path) == {"optframe.ik.arm", "optframe.studies"}
