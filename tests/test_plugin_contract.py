"""The plugin contract: typed parameters, declared stop reasons, sequence parameters, the core
services plugins share (start point, stop-rule check, finite bounds), ``python -m optframe``."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

import optframe
from optframe.algorithm import Algorithm, Outcome, Start, require_stop_rule, start_point
from optframe.errors import BoundsError, ParameterError, RegistryError
from optframe.params import Params, param
from optframe.restart import Restart
from optframe.result import CONVERGED, STOP_REASONS, declare_stop_reason, stop_reason
from optframe.testing import check_result_fields


@dataclass(frozen=True)
class SwarmParams(Params):
    m: int = param(4, "swarm size", low=1)
    weights: tuple[float, ...] = param((0.5, 0.5), "inertia weights, one per phase", low=0, high=1)
    span: tuple[float, float] = param((0.0, 1.0), "fraction of the box to sample")


class Swarm(Algorithm[SwarmParams]):
    """Samples ``m`` points, then declares its own stop reason."""

    name = "test-swarm"
    stop_reasons = {"swarm_collapsed": ("converged", "the swarm collapsed to one point")}

    def run(self, evaluator, start, rng, stopping):
        lo, hi = self.params.span
        X = evaluator.lower + (lo + (hi - lo) * rng.random((self.params.m, evaluator.n))) * (
            evaluator.upper - evaluator.lower
        )
        evaluator.batch(X)
        evaluator.iteration()
        return Outcome("swarm_collapsed", f"weights {self.params.weights}")


def test_params_type_comes_from_the_generic_parameter():
    assert Swarm.params_type is SwarmParams
    s = Swarm(m=3)
    assert isinstance(s.params, SwarmParams) and s.params.m == 3
    from optframe.algorithms.bfgs import BFGS, BFGSParams
    from optframe.algorithms.em import EM, EMParams

    assert EM.params_type is EMParams and BFGS.params_type is BFGSParams
    assert "Params" not in EM.__dict__  # the built-ins use the typed spelling


def test_a_declared_stop_reason_has_a_category():
    assert Swarm.declared_reason("swarm_collapsed").category == "converged"
    assert Swarm.declared_reason("budget") is Algorithm.declared_reason("budget")  # the built-ins are everyone's
    # keyed by the class: not part of the global vocabulary
    assert "swarm_collapsed" not in STOP_REASONS and "swarm_collapsed" not in CONVERGED
    problem = optframe.FunctionProblem(lambda x: float(x @ x), [(-1, 1)] * 2)
    res = optframe.minimize(problem, method=Swarm(m=5), seed=0, max_evals=50)
    assert res.stop_reason == "swarm_collapsed" and res.nfev == 5
    assert res.message.startswith("the swarm collapsed to one point: weights (0.5, 0.5)")
    # the category says how the stage ended; without a judge there is no success claim either way
    assert res.success is None


class Typo(Swarm):
    """Returns a misspelt stop reason."""

    def run(self, evaluator, start, rng, stopping):
        super().run(evaluator, start, rng, stopping)
        return Outcome("swarm_colapsed")


def _line():
    return optframe.FunctionProblem(lambda x: float(x @ x), [(-1, 1)] * 2)


def test_an_undeclared_stop_reason_is_refused_naming_the_class():
    with pytest.raises(
        ParameterError,
        match=r"test_plugin_contract.Typo returned unknown stop reason 'swarm_colapsed'.*"
        r"Valid stop reasons: .*budget.*swarm_collapsed",
    ):
        optframe.minimize(_line(), method=Typo(m=2), seed=0, max_evals=10)
    for bad in ("two words", 3, ""):  # an outcome checks the spelling; the chain checks the declaration
        with pytest.raises(ParameterError, match="a stop reason must be an identifier"):
            Outcome(bad)


class Simplex(Swarm):
    """Declares 'simplex_small' as converged."""

    stop_reasons = {"simplex_small": ("converged", "the simplex became small")}

    def run(self, evaluator, start, rng, stopping):
        super().run(evaluator, start, rng, stopping)
        return Outcome("simplex_small", "here")


class Stuck(Swarm):
    """Another plugin's 'simplex_small': a failure."""

    stop_reasons = {"simplex_small": ("failed", "the simplex collapsed before converging")}

    def run(self, evaluator, start, rng, stopping):
        super().run(evaluator, start, rng, stopping)
        return Outcome("simplex_small", "here")


def test_two_plugins_may_give_one_word_two_meanings():
    a = optframe.minimize(_line(), method=Simplex(m=2), seed=0, max_evals=10)
    b = optframe.minimize(_line(), method=Stuck(m=2), seed=0, max_evals=10)
    assert a.stop_reason == b.stop_reason == "simplex_small"
    assert a.message == "the simplex became small: here"
    assert b.message == "the simplex collapsed before converging: here"
    assert Simplex.declared_reason("simplex_small").category == "converged"
    assert Stuck.declared_reason("simplex_small").category == "failed"
    # in one chain, each stage's reason means what its own class says
    both = optframe.minimize(_line(), method=optframe.Chain([Simplex(m=2), Stuck(m=2)]), seed=0, max_evals=10)
    assert [s.message.split(":")[0] for s in both.stages] == [
        "the simplex became small",
        "the simplex collapsed before converging",
    ]
    # a multi-start stage judges its starts by its own class's categories
    top = optframe.Chain([Swarm(m=3), Stuck(m=2)], tops=[None, 2])
    assert top.run(_line(), seed=0).stages[1].stop_reason == "simplex_small"  # failed: not "converged"
    top = optframe.Chain([Swarm(m=3), Simplex(m=2)], tops=[None, 2])
    assert top.run(_line(), seed=0).stages[1].stop_reason == "converged"
    for cls in (Simplex, Stuck):  # the conformance kit knows a reason from the stage's class, or a restart's body
        check_result_fields(cls)
        check_result_fields(optframe.Chain([Restart(optframe.Chain([cls()]), restarts=2)]))


def test_a_subclass_inherits_and_may_redeclare_its_bases_reasons():
    class Heir(Simplex):
        """Inherits 'simplex_small' and 'swarm_collapsed'."""

    class Redefined(Simplex):
        """Gives 'simplex_small' its own meaning."""

        stop_reasons = {"simplex_small": ("stopped", "stopped at a small simplex")}

    res = optframe.minimize(_line(), method=Heir(m=2), seed=0, max_evals=10)
    assert res.stop_reason == "simplex_small" and res.message == "the simplex became small: here"
    assert Heir.declared_reason("swarm_collapsed").category == "converged"  # from Swarm, two levels up
    assert Redefined.declared_reason("simplex_small").category == "stopped"
    assert Simplex.declared_reason("simplex_small").category == "converged"  # the base keeps its own
    with pytest.raises(ParameterError, match=r"Swarm returned unknown stop reason 'simplex_small'"):
        Swarm.declared_reason("simplex_small")  # a base does not see its subclasses' reasons


def test_a_class_may_not_give_a_builtin_another_category():
    with pytest.raises(RegistryError, match=r"'budget' is already declared as 'stopped' by optframe; .*Odd declares"):

        class Odd(Swarm):
            stop_reasons = {"budget": ("failed", "?")}

    with pytest.raises(ParameterError, match=r"Bad: stop reason 'x': category must be one of"):

        class Bad(Swarm):
            stop_reasons = {"x": ("finished", "?")}


def test_stop_reason_categories_are_closed_and_consistent():
    with pytest.raises(ParameterError, match="category must be one of converged, stopped, failed"):
        declare_stop_reason("test_odd", "finished", "?")
    with pytest.raises(RegistryError, match="'gtol' is already declared as 'converged'"):
        declare_stop_reason("gtol", "failed", "?")
    declare_stop_reason("gtol", "converged", "again")  # the same meaning again is fine
    assert {stop_reason(r).category for r in ("budget", "max_iter", "time", "callback")} == {"stopped"}
    assert {stop_reason(r).category for r in ("stalled", "nonfinite")} == {"failed"}


def test_sequence_parameters_from_python_and_spec():
    assert Swarm(weights=[0.1, 0.2, 0.3]).params.weights == (0.1, 0.2, 0.3)
    assert Swarm(weights=np.array([1, 0])).params.weights == (1.0, 0.0)
    with pytest.raises(ParameterError, match=r"SwarmParams.weights\[1\] = 2.0 is outside \[0, 1\]"):
        Swarm(weights=(0.5, 2.0))
    with pytest.raises(ParameterError, match=r"span must be tuple\[float, float\] \(2 items\); got \(0.1,\)"):
        Swarm(span=(0.1,))
    with pytest.raises(ParameterError, match=r"weights\[0\] must be float; got 'a'"):
        Swarm(weights=("a",))
    with pytest.raises(ParameterError, match=r"weights must be tuple\[float, \.\.\.\]; got 0.5 \(float\)"):
        Swarm(weights=0.5)
    optframe.register_algorithm("test-swarm", Swarm)
    try:
        problem = optframe.FunctionProblem(lambda x: float(x @ x), [(-1, 1)] * 2)
        res = optframe.minimize(problem, method="test-swarm(weights=(1.0, 2e-1), span=[0.2, 0.4])", seed=1)
        assert res.method == "test-swarm(weights=(1.0, 0.2), span=(0.2, 0.4))"
        again = optframe.minimize(problem, method=res.method, seed=1)
        np.testing.assert_array_equal(again.x, res.x)
    finally:
        optframe.registry.algorithms.remove("test-swarm")


def test_start_point_is_one_service():
    problem = optframe.FunctionProblem(lambda x: float(x @ x), [(-2, 4), (None, 3), (1, None)])
    ev = optframe.Evaluator(problem)
    np.testing.assert_array_equal(start_point(ev, Start()), [1.0, 0.0, 1.0])  # centre; nearest 0 if unbounded
    given = Start(np.array([[0.5, 0.5, 1.5], [1.0, 1.0, 2.0]]), np.array([3.0, 1.0]))
    np.testing.assert_array_equal(start_point(ev, given), [1.0, 1.0, 2.0])  # the best start point
    with pytest.raises(BoundsError, match="needs finite bounds"):
        start_point(ev, Start(), np.random.default_rng(0))
    box = optframe.Evaluator(optframe.FunctionProblem(lambda x: 0.0, [(0, 1)] * 3))
    x = start_point(box, Start(), np.random.default_rng(0))
    np.testing.assert_array_equal(x, np.random.default_rng(0).random(3))


def test_require_stop_rule_is_one_service():
    ev = optframe.Evaluator(optframe.FunctionProblem(lambda x: 0.0, [(0, 1)]))
    with pytest.raises(ParameterError, match="swarm never stops by itself"):
        require_stop_rule(ev, "swarm")
    require_stop_rule(ev, "swarm", cap=10)
    require_stop_rule(optframe.Evaluator(ev.problem, max_evals=5), "swarm")
    for method in ("random_search", "mdfp(max_iter=None)", "bfgs(max_iter=None)", "scipy:de(max_iter=None)"):
        with pytest.raises(ParameterError, match="never stops by itself"):
            optframe.minimize(lambda x: float(x @ x), [(0, 1)] * 2, method=method, max_evals=None)


def test_the_chain_checks_finite_bounds_for_every_stage_that_needs_them():
    fun = lambda x: float(x @ x)  # noqa: E731
    with pytest.raises(BoundsError, match=r"^em needs finite bounds"):
        optframe.minimize(fun, [(0, 1), (0, None)], method="bfgs>em", x0=[0.5, 0.5])
    with pytest.raises(BoundsError, match=r"^nlopt:gn_crs2_lm needs finite bounds"):
        optframe.minimize(fun, [(0, 1), (0, None)], method="nlopt:gn_crs2_lm", x0=[0.5, 0.5])
    assert optframe.minimize(fun, [(0, 1), (0, None)], method="bfgs", max_evals=50).fun < 1e-12


def test_update_rules_are_objects_and_steps_are_values():
    from optframe.algorithms.bfgs import BFGS
    from optframe.algorithms.dfp import DFP
    from optframe.algorithms.quasi_newton import (
        BFGS_UPDATE,
        DFP_UPDATE,
        FixedStep,
        LineSearchMethod,
        QuasiNewton,
        Step,
        StepFailure,
        bfgs_update,
        dfp_update,
    )

    assert issubclass(DFP, LineSearchMethod) and issubclass(BFGS, LineSearchMethod)
    assert DFP.update is DFP_UPDATE and BFGS.update is BFGS_UPDATE
    rng = np.random.default_rng(3)
    H, p, q = np.eye(3), rng.random(3), rng.random(3)
    np.testing.assert_array_equal(DFP_UPDATE.update(H, p, q), dfp_update(H, p, q))
    np.testing.assert_array_equal(BFGS_UPDATE.update(H, p, q), bfgs_update(H, p, q))
    assert QuasiNewton("bfgs", FixedStep(0.1), gtol=1e-6, cap=1).update is BFGS_UPDATE
    with pytest.raises(ParameterError, match="unknown inverse-Hessian update 'sr1'"):
        QuasiNewton("sr1", FixedStep(0.1), gtol=1e-6, cap=1)
    ev = optframe.Evaluator(optframe.FunctionProblem(lambda x: float(x @ x), [(0, 1)] * 2, jac=lambda x: 2 * x))
    x = np.array([1.0, 1.0])
    f, g = ev.value_and_grad(x)
    assert isinstance(FixedStep(0.25)(ev, x, f, g, -g, None), Step)
    failed = FixedStep(0.25)(ev, x, f, g, g, None)  # uphill into the corner: the projected step is zero
    assert isinstance(failed, StepFailure) and "projected step is zero" in failed.reason


def test_python_dash_m_optframe():
    out = subprocess.run(
        [sys.executable, "-m", "optframe", "solve", "hedar:branin", "--seed", "1", "--max-evals", "200", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert '"nfev": 200' in out
    assert subprocess.run([sys.executable, "-m", "optframe"], capture_output=True).returncode == 2  # help


def test_a_plugin_written_the_old_way_still_works():
    """What plugins on other branches look like: ``Params =``, quasi_newton.require_cap and
    peers._common.start_point (argument order of old); each warns, and each still works."""
    from optframe.algorithms.peers import _common
    from optframe.algorithms.quasi_newton import require_cap

    @dataclass(frozen=True)
    class OldParams(Params):
        max_iter: int | None = param(None, "cap", low=1)

    with pytest.warns(DeprecationWarning, match="'Params' is deprecated"):

        class OldLocal(Algorithm):
            name = "test-old-local"
            Params = OldParams
            role = "local"

            def run(self, evaluator, start, rng, stopping):
                require_cap(self.name, self.params.max_iter, evaluator)
                x = _common.start_point(start, evaluator, self.name)
                evaluator(x)
                return Outcome("converged")

    problem = optframe.FunctionProblem(lambda x: float(x @ x), [(-1, 3)] * 2)
    with pytest.warns(DeprecationWarning) as record:
        res = optframe.minimize(problem, method=OldLocal(), max_evals=10)
    messages = " ".join(str(w.message) for w in record)
    assert "require_cap is deprecated" in messages and "start_point is deprecated" in messages
    np.testing.assert_array_equal(res.x, [1.0, 1.0])
    with (
        pytest.warns(DeprecationWarning, match="require_cap is deprecated"),
        pytest.raises(ParameterError, match="never stops"),
    ):
        optframe.minimize(problem, method=OldLocal(), max_evals=None)


def test_no_built_in_plugin_uses_the_deprecated_params_spelling():
    # Issue 15: the class variable `Params` shadowed the imported class; the built-ins name
    # their parameters in the base (Algorithm[XParams]) or in params_type.
    from optframe.registry import algorithms

    legacy = set()
    for name in algorithms.names():
        obj = algorithms.get(name)
        if isinstance(obj, type):
            legacy |= {
                f"{k.__module__}.{k.__qualname__}"
                for k in obj.__mro__
                if "Params" in vars(k) and k.__module__.startswith("optframe.")
            }
    assert not legacy, f"built-in algorithms with `Params = ...` in the class body: {sorted(legacy)}"
