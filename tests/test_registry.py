"""The registry: entry points (built-ins and a simulated third-party package), duplicates, specs."""

from __future__ import annotations

import textwrap

import pytest

import optframe
from optframe.errors import RegistryError, UnknownNameError
from optframe.registry import algorithms, problems
from optframe.spec import StageSpec, parse_chain

PLUGIN_CODE = '''
from dataclasses import dataclass

import numpy as np

import optframe
from optframe.params import Params, param


@dataclass(frozen=True)
class CornerParams(Params):
    corner: float = param(1.0, "which corner to try", low=0, high=1)


class Corner(optframe.Algorithm):
    """Evaluates one corner of the box."""

    name = "corner"
    Params = CornerParams
    stochastic = False

    def run(self, evaluator, start, rng, stopping):
        lo, up = evaluator.lower, evaluator.upper
        evaluator(lo + self.params.corner * (up - lo))
        evaluator.iteration()
        return optframe.Outcome("converged")


class Plane(optframe.Problem):
    """A tilted plane."""

    def __init__(self, n=2):
        super().__init__(0, 1, n=n, name=f"plane({n})", f_star=0.0, x_star=np.zeros(n))

    def _evaluate(self, X):
        return X.sum(axis=1)


FAMILY = {"plane": Plane}
'''


def _fake_distribution(root, name, entry_points_txt):
    pkg = root / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text(PLUGIN_CODE)
    info = root / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points_txt))


@pytest.fixture
def plugin_path(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    monkeypatch.undo()
    algorithms.reload()
    problems.reload()


def test_builtins_register_through_entry_points():
    assert "random_search" in algorithms.names()
    assert "optframe" in algorithms.source("random_search")


def test_a_third_party_package_is_found_by_name(plugin_path):
    _fake_distribution(plugin_path, "myplug", """
        [optframe.algorithms]
        corner = myplug:Corner
        [optframe.problems]
        mine = myplug:FAMILY
    """)
    algorithms.reload()
    problems.reload()
    assert "corner" in algorithms.names() and "mine:plane" in problems.names()
    res = optframe.minimize("mine:plane(n=3)", method="corner(corner=0.0)", max_evals=5)
    assert res.fun == 0.0 and res.success and res.problem == "plane(3)"
    assert "myplug" in algorithms.source("corner")


def test_duplicate_names_are_refused(plugin_path):
    _fake_distribution(plugin_path, "clash", """
        [optframe.algorithms]
        random_search = clash:Corner
    """)
    with pytest.raises(RegistryError, match="duplicate algorithm name 'random_search'.*clash"):
        algorithms.reload()


def test_a_broken_plugin_names_itself(plugin_path):
    _fake_distribution(plugin_path, "broken", """
        [optframe.algorithms]
        nothing = broken:DoesNotExist
    """)
    with pytest.raises(RegistryError, match="cannot load algorithm plugin 'nothing' from broken"):
        algorithms.reload()


def test_runtime_registration_refuses_duplicates():
    with pytest.raises(RegistryError, match="duplicate"):
        optframe.register_algorithm("random_search", object)


def test_unknown_problem_suggests():
    with pytest.raises(UnknownNameError, match="unknown problem"):
        optframe.make_problem("no_such_problem(n=2)")


def test_alias_expands_and_refuses_parameters():
    optframe.register_algorithm("test-two", optframe.Alias("random_search(max_iter=1)>random_search(batch=7)", "two stages"))
    try:
        chain = optframe.make_algorithm("test-two")
        assert chain.spec == "random_search(max_iter=1)>random_search(batch=7)"
        with pytest.raises(optframe.SpecError, match="is an alias"):
            optframe.make_algorithm("test-two(batch=3)")
    finally:
        algorithms.remove("test-two")


def test_spec_parser():
    assert parse_chain(" em(m=10, max_iter=30) > mdfp(step=0.5, gtol=1e-6, mode=fast, name='a>b') ") == [
        StageSpec("em", {"m": 10, "max_iter": 30}),
        StageSpec("mdfp", {"step": 0.5, "gtol": 1e-6, "mode": "fast", "name": "a>b"}),
    ]
    assert parse_chain("scipy:de(bounds=(1, -2.5), flag=True, none=None)") == [
        StageSpec("scipy:de", {"bounds": (1, -2.5), "flag": True, "none": None})]
    assert parse_chain("em-mdfp") == [StageSpec("em-mdfp")]


def test_reload_keeps_plugins_registered_at_run_time():
    optframe.register_algorithm("test-kept", optframe.Alias("random_search", "kept"))
    try:
        algorithms.reload()
        assert "test-kept" in algorithms.names()
    finally:
        algorithms.remove("test-kept")
