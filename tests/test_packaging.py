"""Packaging: every package folder is listed, and nothing called algorithms/problems is installed."""

from __future__ import annotations

import importlib.util
import pathlib
import sys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPPING = {
    "optframe": "optframe",
    "algorithms": "optframe.algorithms",
    "problems": "optframe.problems",
    "studies": "optframe.studies",
    "ik": "optframe.ik",
}


def _declared():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return set(config["tool"]["setuptools"]["packages"])


def test_every_package_folder_is_listed_in_pyproject():
    found = set()
    for top, dotted in MAPPING.items():
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top)
            found.add(".".join([dotted, *rel.parts]) if rel.parts else dotted)
    assert found <= _declared(), f"package folders missing from pyproject.toml: {sorted(found - _declared())}"


def test_plugins_install_under_the_optframe_namespace():
    assert importlib.util.find_spec("optframe.algorithms") is not None
    assert importlib.util.find_spec("optframe.problems") is not None
    spec = importlib.util.find_spec("optframe.algorithms.random_search")
    assert spec is not None and spec.origin.endswith("algorithms/random_search.py")


def test_py_typed_is_shipped():
    assert (ROOT / "optframe" / "py.typed").exists()


def test_no_top_level_algorithms_or_problems_package_is_installed(tmp_path):
    import subprocess

    tops = ("algorithms", "problems", "studies", "ik")
    code = f"import importlib.util as u; print(*[u.find_spec(name) for name in {tops!r}])"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["None"] * len(tops)


def test_the_wings_install_under_the_optframe_namespace():
    for name, folder in (("optframe.studies.store", "studies/store.py"), ("optframe.ik.engine", "ik/engine.py")):
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin.endswith(folder)


def test_the_old_ik_import_path_still_works():
    import optframe.ik
    import optframe.problems.ik

    assert optframe.problems.ik.solve_ik is optframe.ik.solve_ik
    assert set(optframe.problems.ik.__all__) == set(optframe.ik.__all__)
