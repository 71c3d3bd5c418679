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


class Corner(optframe.Algorithm[CornerParams]):
    """Evaluates one corner of the box."""

    name = "corner"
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


class Unnamed(Corner):
    """Corner without a name of its own."""

    name = ""


class Swarm(Corner):
    """Corner whose class name disagrees with its registration."""

    name = "swarm"


def plane_factory(n=2):
    return Plane(n=n)


def buggy_factory(n=2):
    return Plane(n=n, bogus=1)  # a bug inside the factory: its TypeError must come out as it is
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
    _fake_distribution(
        plugin_path,
        "myplug",
        """
        [optframe.algorithms]
        corner = myplug:Corner
        [optframe.problems]
        mine = myplug:FAMILY
    """,
    )
    algorithms.reload()
    problems.reload()
    assert "corner" in algorithms.names() and "mine:plane" in problems.names()
    res = optframe.minimize("mine:plane(n=3)", method="corner(corner=0.0)", max_evals=5)
    assert res.fun == 0.0 and res.success and res.problem == "plane(3)"
    assert "myplug" in algorithms.source("corner")


def test_duplicate_names_are_refused_and_the_others_still_work(plugin_path):
    _fake_distribution(
        plugin_path,
        "clash",
        """
        [optframe.algorithms]
        random_search = clash:Corner
    """,
    )
    algorithms.reload()
    with pytest.raises(RegistryError, match="duplicate algorithm name 'random_search'.*clash"):
        algorithms.get("random_search")
    assert "random_search" in algorithms.broken() and "random_search" not in algorithms
    assert optframe.minimize("hedar:branin", method="em>bfgs", seed=0, max_evals=100).nfev == 100


def test_a_broken_plugin_names_itself_and_disables_nothing_else(plugin_path):
    _fake_distribution(
        plugin_path,
        "broken",
        """
        [optframe.algorithms]
        nothing = broken:DoesNotExist
        crash = broken_missing_module:Thing
    """,
    )
    algorithms.reload()
    res = optframe.minimize("hedar:branin", method="em>bfgs", seed=0, max_evals=100)
    assert res.method == "em>bfgs" and res.nfev == 100
    with pytest.raises(RegistryError, match="cannot load algorithm plugin 'nothing' from broken.*DoesNotExist"):
        optframe.make_algorithm("nothing")
    with pytest.raises(RegistryError, match="cannot load algorithm plugin 'crash'.*ModuleNotFoundError"):
        algorithms.get("crash")
    broken = algorithms.broken()
    assert set(broken) == {"nothing", "crash"} and "em" in algorithms.names()


def test_optframe_list_shows_broken_plugins_with_their_error(plugin_path, capsys):
    from optframe.cli import main

    _fake_distribution(
        plugin_path,
        "broken",
        """
        [optframe.algorithms]
        nothing = broken:DoesNotExist
    """,
    )
    algorithms.reload()
    assert main(["list", "algorithms"]) == 0
    out = capsys.readouterr().out
    assert "em  [global]" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("nothing"))
    assert "[broken]" in line and "cannot load algorithm plugin 'nothing'" in line and "DoesNotExist" in line


def test_entry_points_load_on_demand(plugin_path):
    """Asking for em>bfgs imports em and bfgs, not the other plugins (nor a broken one)."""
    import subprocess
    import sys

    code = (
        "import sys, optframe; optframe.minimize('hedar:branin', method='em>bfgs', seed=0, max_evals=50); "
        "print(sorted(m for m in sys.modules if m.startswith('optframe.algorithms.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = eval(out)
    assert "optframe.algorithms.em" in loaded and "optframe.algorithms.bfgs" in loaded
    assert not any(m.startswith("optframe.algorithms.peers") for m in loaded), loaded
    assert "optframe.algorithms.ccd" not in loaded


def test_the_registered_name_wins_over_the_class_name(plugin_path):
    _fake_distribution(
        plugin_path,
        "named",
        """
        [optframe.algorithms]
        pso2 = named:Swarm
        anon = named:Unnamed
    """,
    )
    algorithms.reload()
    for name in ("pso2", "anon"):
        res = optframe.minimize("hedar:branin", method=f"{name}(corner=0.5)>bfgs", seed=0, max_evals=50)
        assert res.method == f"{name}(corner=0.5)>bfgs"
        again = optframe.minimize("hedar:branin", method=res.method, seed=0, max_evals=50)  # re-runnable
        assert again.method == res.method and again.fun == res.fun
        assert res.stages[0].method == f"{name}(corner=0.5)"
    cls = algorithms.get("anon")
    assert cls().name == "anon" and cls(corner=0.5).spec == "anon(corner=0.5)"  # built directly: the same name
    assert optframe.minimize("hedar:branin", method=cls(corner=0.5), max_evals=5).method == "anon(corner=0.5)"
    with pytest.raises(optframe.ParameterError, match="pso2: unknown parameter 'corners'"):
        optframe.make_algorithm("pso2(corners=1)")


def test_the_registry_stamps_the_names_it_loads_a_class_under():
    class Plain(optframe.Algorithm):
        """Registered at run time under two names."""

        def run(self, evaluator, start, rng, stopping):
            evaluator(evaluator.lower)
            return optframe.Outcome("converged")

    class Heir(Plain):
        """Never registered."""

    class Declared(Plain):
        """Never registered, with a name of its own."""

        name = "declared"

    assert Plain().name == "Plain" and Declared().name == "declared"  # not loaded: its name, else its class name
    optframe.register_algorithm("test-plain", Plain)
    optframe.register_algorithm("test-plain-too", Plain)
    try:
        assert Plain.registered_names == ("test-plain", "test-plain-too")
        assert Plain().name == "test-plain"  # built directly: the first name it was loaded under
        assert optframe.make_algorithm("test-plain-too").stages[0].name == "test-plain-too"  # as looked up
        assert Heir.registered_names == () and Heir().name == "Heir"  # a subclass does not inherit the stamp
        algorithms.remove("test-plain")
        assert Plain.registered_names == ("test-plain-too",) and Plain().name == "test-plain-too"
    finally:
        algorithms.remove("test-plain")
        algorithms.remove("test-plain-too")
    assert Plain.registered_names == () and Plain().name == "Plain"


def test_the_deprecated_params_spelling_still_works():
    from optframe.params import Params, param

    class OldParams(Params):
        k: int = param(2, "k", low=1)

    import dataclasses

    OldParams = dataclasses.dataclass(frozen=True)(OldParams)
    with pytest.warns(DeprecationWarning, match="'Params' is deprecated"):

        class Old(optframe.Algorithm):
            name = "old"
            Params = OldParams

            def run(self, evaluator, start, rng, stopping):
                evaluator(evaluator.lower)
                return optframe.Outcome("converged", str(self.params.k))

    assert Old.params_type is OldParams and Old(k=3).params.k == 3
    with pytest.warns(DeprecationWarning, match="use params_type"):
        assert Old.Params is OldParams
    res = optframe.minimize("hedar:branin", method=Old(k=5), max_evals=5)
    assert res.nfev == 1 and res.message.endswith("5")


def test_make_problem_binds_first_and_lets_the_factory_errors_through(plugin_path):
    _fake_distribution(
        plugin_path,
        "factories",
        """
        [optframe.problems]
        test-plane = factories:plane_factory
        test-buggy = factories:buggy_factory
    """,
    )
    problems.reload()
    assert optframe.make_problem("test-plane(n=3)").n == 3
    with pytest.raises(UnknownNameError, match="unknown parameter 'm'.*Valid parameters: n"):
        optframe.make_problem("test-plane(m=3)")
    with pytest.raises(TypeError, match="bogus") as info:
        optframe.make_problem("test-buggy(n=3)")
    assert not isinstance(info.value, optframe.ParameterError)


def test_a_missing_factory_argument_is_the_caller_error():
    from optframe.registry import register_problem

    def needs_k(k):
        raise AssertionError("not called")

    register_problem("test-needs-k", needs_k)
    try:
        with pytest.raises(optframe.ParameterError, match="test-needs-k.*missing a required argument: 'k'"):
            optframe.make_problem("test-needs-k")
    finally:
        problems.remove("test-needs-k")


def test_runtime_registration_refuses_duplicates_and_non_plugins():
    with pytest.raises(RegistryError, match="duplicate"):
        optframe.register_algorithm("random_search", object)
    with pytest.raises(RegistryError, match="cannot register algorithm 'test-obj': .* is not an Algorithm subclass"):
        optframe.register_algorithm("test-obj", object())
    with pytest.raises(RegistryError, match="cannot register problem 'test-num': 3 is not a problem factory"):
        optframe.register_problem("test-num", 3)


def test_an_entry_point_that_is_not_a_plugin_is_broken(plugin_path):
    _fake_distribution(
        plugin_path,
        "wrong",
        """
        [optframe.algorithms]
        notalgo = wrong:plane_factory
    """,
    )
    algorithms.reload()
    with pytest.raises(RegistryError, match="algorithm plugin 'notalgo' from wrong .* is not an Algorithm subclass"):
        algorithms.get("notalgo")


def test_unknown_problem_suggests():
    with pytest.raises(UnknownNameError, match="unknown problem"):
        optframe.make_problem("no_such_problem(n=2)")


def test_alias_expands_and_refuses_parameters():
    alias = optframe.Alias("random_search(max_iter=1)>random_search(batch=7)", "two stages")
    optframe.register_algorithm("test-two", alias)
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
        StageSpec("scipy:de", {"bounds": (1, -2.5), "flag": True, "none": None})
    ]
    assert parse_chain("em-mdfp") == [StageSpec("em-mdfp")]


def test_reload_keeps_plugins_registered_at_run_time():
    optframe.register_algorithm("test-kept", optframe.Alias("random_search", "kept"))
    try:
        algorithms.reload()
        assert "test-kept" in algorithms.names()
    finally:
        algorithms.remove("test-kept")
