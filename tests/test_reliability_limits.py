"""Limits that hold and honest results (issue 14 items 1-4 and 6; issue 15 item 3's budget latch).

Each test here fails on the code before the fix: the time limit was checked between batches
only, ``success`` was "the last stage converged" without a judge, bounds given with a registry
problem were ignored, non-finite parameters were accepted, scipy's keywords gave "ambiguous
for the chain", a plugin that swallowed the budget signal reported its own stop reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pytest

import optframe
from optframe.errors import BoundsError, ParameterError, ShapeError
from optframe.registry import algorithms

from support import make_sphere


# ---------------------------------------------------------------------- the budget latch
@dataclass(frozen=True)
class _SwallowParams(optframe.Params):
    iterations: int = optframe.param(50, "batches tried", low=1)


class _Swallower(optframe.Algorithm[_SwallowParams]):
    """A misbehaving plugin: catches every exception around the evaluator and goes on."""

    name = "test_swallower"

    def run(self, evaluator, start, rng, stopping):
        for _ in range(self.params.iterations):
            try:
                evaluator.batch(evaluator.lower + rng.random((7, evaluator.n)) * (evaluator.upper - evaluator.lower))
                evaluator.iteration()
            except Exception:  # the bug the latch defends against
                pass
        return optframe.Outcome("max_iter", "ran all its iterations")


@pytest.fixture
def swallower():
    algorithms.add("test_swallower", _Swallower)
    yield
    algorithms.remove("test_swallower")


@pytest.mark.parametrize("method", ["test_swallower", "test_swallower>random_search(batch=5)"])
def test_a_plugin_that_swallows_the_budget_signal_still_reports_budget(swallower, method):
    problem, rec = make_sphere(False)
    res = optframe.minimize(problem, method=method, seed=1, max_evals=30)
    assert res.stop_reason == "budget", res.message
    assert res.nfev == 30 == rec.nfev  # no evaluation past the budget, in this stage or the next
    assert "budget" in res.message


def test_a_swallowed_target_signal_ends_the_run_and_nothing_is_evaluated_after_it(swallower):
    problem, rec = make_sphere(False)
    res = optframe.minimize(problem, method="test_swallower", seed=1, max_evals=10_000, target=0.5)
    assert res.stop_reason == "target" and res.fun <= 0.5
    assert rec.nfev == res.nfev < 50 * 7  # the plugin's later batches were refused, not evaluated


def test_a_swallowed_callback_stop_is_reported_as_callback(swallower):
    problem, rec = make_sphere(False)
    res = optframe.minimize(problem, method="test_swallower", seed=1, callback=lambda info: info.nit >= 3)
    assert res.stop_reason == "callback" and rec.nfev == 3 * 7


def test_a_swallowed_time_limit_is_reported_as_time(swallower, monkeypatch):
    clock = _fake_clock(monkeypatch, 2.0**-9)  # each evaluation costs 1/512 s of the fake clock
    res = optframe.minimize(
        clock.objective,
        [(-1, 1)] * 2,
        method="test_swallower(iterations=1000)",
        seed=1,
        max_evals=None,
        max_time=2.0**-4,
    )
    assert res.stop_reason == "time"
    # evaluations start at 0, 1/512, ..., 32/512 = the limit; the plugin's later batches are refused
    assert len(clock.starts) == res.nfev == 33
    assert res.time == 33 * 2.0**-9  # one evaluation past the limit, on a clock load cannot move


# ---------------------------------------------------------------------- item 1: max_time
def _sleepy(delay):
    calls = []

    def f(x):
        calls.append(time.perf_counter())
        time.sleep(delay)
        return float(np.sum(np.asarray(x) ** 2))

    return f, calls


class _FakeClock:
    """The evaluator's clock, advanced only by the objective: each call costs ``delay`` seconds."""

    def __init__(self, delay):
        self.now, self.delay, self.starts = 1000.0, delay, []

    def perf_counter(self):
        return self.now

    def objective(self, x):
        self.starts.append(self.now)
        self.now += self.delay
        return float(np.sum(np.asarray(x) ** 2))


def _fake_clock(monkeypatch, delay):
    """The fake clock as the clock of the evaluator (the limit) and of the stages (``Result.time``)."""
    import optframe.evaluator
    import optframe.stages

    clock = _FakeClock(delay)
    monkeypatch.setattr(optframe.evaluator, "time", clock)
    monkeypatch.setattr(optframe.stages, "time", clock)
    return clock


@pytest.mark.parametrize("method", ["em(m=20)", "random_search(batch=50)", "em>bfgs"])
def test_no_evaluation_starts_after_the_time_limit(method, monkeypatch):
    # The exact rule, on a clock that only the objective moves (so machine load cannot blur it):
    # the clock is read before every evaluation, so each one starts by the limit and the run ends
    # at most one evaluation past it. Before the fix em(m=20) ran its whole first batch of 20.
    clock = _fake_clock(monkeypatch, 0.0625)  # (binary fractions: the sums are exact)
    res = optframe.minimize(clock.objective, [(-1, 1)] * 3, method=method, seed=0, max_evals=None, max_time=0.25)
    assert res.stop_reason == "time", res.message
    assert len(clock.starts) == res.nfev == 5  # started at 0, 1/16, ..., 1/4 s: the last one exactly at the limit
    assert all(start - 1000.0 <= 0.25 for start in clock.starts)


@pytest.mark.parametrize("method", ["em(m=20)", "random_search(batch=50)", "em>bfgs"])
def test_max_time_overshoots_by_at_most_one_evaluation(method, monkeypatch):
    # The run's reported time, on the same fake clock: the limit plus the one evaluation that
    # started exactly at it (on the real clock, plus the bookkeeping between evaluations).
    delay, limit = 0.0625, 0.25
    clock = _fake_clock(monkeypatch, delay)
    res = optframe.minimize(clock.objective, [(-1, 1)] * 3, method=method, seed=0, max_evals=None, max_time=limit)
    assert res.stop_reason == "time", res.message
    assert len(clock.starts) == res.nfev
    assert limit < res.time <= limit + delay


def test_a_batch_cut_by_the_time_limit_keeps_its_evaluated_points():
    f, calls = _sleepy(0.02)
    problem = optframe.FunctionProblem(f, [(-1, 1)] * 2)
    ev = optframe.Evaluator(problem, max_time=0.05)
    X = np.linspace(-1, 1, 40).reshape(20, 2)
    with pytest.raises(optframe.errors.TimeLimitReached):
        ev.batch(X)
    assert 2 <= ev.nfev == len(calls) < 20
    assert ev.best_x is not None  # the evaluated part was recorded like a budget cut
    with pytest.raises(optframe.errors.TimeLimitReached):
        ev(np.zeros(2))
    assert ev.nfev == len(calls)


# ---------------------------------------------------------------------- item 2: success
def test_success_is_none_without_a_known_optimum():
    # rotated and shifted: the default's first descent starts at the box centre, which is the
    # plain Rastrigin's minimiser, and its axis scan solves any separable one
    Q = np.linalg.qr(np.random.default_rng(0).standard_normal((10, 10)))[0]

    def rastrigin(x):
        z = Q @ (x - 1.25)
        return float(10 * z.size + np.sum(z**2 - 10 * np.cos(2 * np.pi * z)))

    res = optframe.minimize(rastrigin, [(-5.12, 5.12)] * 10, seed=0, max_evals=3000)
    assert res.fun > 1.0  # a local minimum, not the global one ...
    assert res.success is None  # ... and no claim either way (it was True before: "the last stage converged")
    assert all(s.success is None for s in res.stages)


def test_f_star_or_a_target_gives_a_real_judge():
    def sphere(x):
        return float(np.sum((x - 0.3) ** 2))

    judged = optframe.minimize(sphere, [(-1, 1)] * 2, method="bfgs", x0=[0.0, 0.0], f_star=0.0, seed=0)
    assert judged.success is True
    missed = optframe.minimize(
        lambda x: sphere(x) + 1.0, [(-1, 1)] * 2, method="bfgs", x0=[0.0, 0.0], f_star=0.0, seed=0
    )
    assert missed.success is False and missed.fun == pytest.approx(1.0)
    target = optframe.minimize(sphere, [(-1, 1)] * 2, method="random_search", seed=0, max_evals=200, target=0.05)
    assert target.success is True and target.stop_reason == "target"
    short = optframe.minimize(sphere, [(-1, 1)] * 2, method="random_search", seed=0, max_evals=3, target=1e-12)
    assert short.success is False
    with pytest.raises(ParameterError, match="f_star must be a finite number"):
        optframe.minimize(sphere, [(-1, 1)] * 2, f_star=float("nan"))


def test_a_registry_problem_is_still_judged_by_its_optimum():
    res = optframe.minimize("hedar:sphere(n=3)", method="bfgs", x0=[0.5, 0.5, 0.5], seed=0)
    assert res.success is True


# ---------------------------------------------------------------------- item 3: bounds
def test_bounds_given_with_a_registry_problem_are_refused_not_ignored():
    with pytest.raises(BoundsError, match=r"bounds given with the registry problem 'hedar:sphere\(n=3\)'"):
        optframe.minimize("hedar:sphere(n=3)", [(0.5, 1)] * 3)
    with pytest.raises(BoundsError, match="jac given with the registry problem"):
        optframe.minimize("hedar:sphere(n=3)", jac=lambda x: 2 * x)


# ---------------------------------------------------------------------- item 4: ranges
@pytest.mark.parametrize(
    "spec, name",
    [
        ("mdfp(step=1e999)", "step"),
        ("mdfp(gtol=1e999)", "gtol"),
        ("em(delta=1e999)", "delta"),
        ("lm(mu0=1e999)", "mu0"),
        ("mdfp(step=-1e999)", "step"),
    ],
)
def test_non_finite_parameters_are_refused_naming_the_value(spec, name):
    with pytest.raises(ParameterError, match=rf"{name} = -?inf is (not a finite number|outside)"):
        optframe.make_algorithm(spec)


# ---------------------------------------------------------------------- item 6: messages
def test_a_typo_of_an_option_names_the_closest_with_the_default_chain():
    with pytest.raises(ParameterError, match=r"unknown option 'max_eval'; did you mean 'max_evals'\?"):
        optframe.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, max_eval=100)
    with pytest.raises(ParameterError, match=r"unknown option 'max_tme'; did you mean 'max_time'\?"):
        optframe.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, max_tme=1)


def test_scipy_keywords_work_as_a_scipy_user_expects():
    def shifted(x, a, b):
        return float(np.sum((x - a) ** 2) + b)

    res = optframe.minimize(
        shifted,
        [(-1, 1)] * 2,
        method="bfgs",
        x0=[0, 0],
        args=(0.25, 1.0),
        tol=1e-10,
        options={"maxiter": 50, "disp": False},
    )
    np.testing.assert_allclose(res.x, [0.25, 0.25], atol=1e-6)
    assert res.fun == pytest.approx(1.0)
    capped = optframe.minimize(
        shifted, [(-1, 1)] * 2, method="random_search", args=(0.25, 1.0), seed=0, options={"maxfev": 37}
    )
    assert capped.nfev == 37 and capped.stop_reason == "budget"
    one_arg = optframe.minimize(
        lambda x, a: float(np.sum((x - a) ** 2)), [(-1, 1)] * 2, method="bfgs", x0=[0, 0], args=0.5
    )
    np.testing.assert_allclose(one_arg.x, [0.5, 0.5], atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"disp": True}, r"disp=True: optframe prints nothing during a run"),
        ({"options": {"maxiter": 5, "xatol": 1e-3}}, r"options\['xatol'\] has no optframe meaning"),
        ({"options": 5}, r"options must be a dict like scipy's"),
        ({"constraints": ()}, r"constraints= is not supported: optframe minimises over a box"),
        ({"hess": None}, r"hess= is not supported"),
        ({"tol": 1e-6, "gtol": 1e-6}, r"give tol \(scipy's name\) or gtol, not both"),
    ],
)
def test_scipy_keywords_without_a_meaning_here_are_explained(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        optframe.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, **kwargs)


def test_a_chain_stage_parameter_is_still_called_ambiguous():
    with pytest.raises(ParameterError, match=r"options \['m'\] are ambiguous for the chain"):
        optframe.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, method="em>bfgs", m=5)


def test_an_objective_returning_none_says_none():
    def forgot_return(x):
        float(np.sum(x**2))

    with pytest.raises(ShapeError, match=r"returned None at x = \[.*\] \(a missing return\?\)"):
        optframe.minimize(forgot_return, [(-1, 1)] * 2, seed=0)


def test_a_raising_callback_is_wrapped_naming_the_callback():
    def watcher(info):
        raise KeyError("oops")

    from optframe.errors import CallbackError

    with pytest.raises(CallbackError, match=r"callback .*watcher raised KeyError: 'oops' at iteration 1"):
        optframe.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, seed=0, callback=watcher)


@pytest.mark.parametrize(
    "rule, value, message",
    [
        ("max_time", float("inf"), r"max_time must be a positive number \(finite\), got inf"),
        ("gtol", float("inf"), r"gtol must be a positive number \(finite\), got inf"),
        ("target", float("inf"), r"target must be a finite number, got inf"),
        ("target", float("-inf"), r"target must be a finite number, got -inf"),
    ],
)
def test_non_finite_stopping_rules_are_refused(rule, value, message):
    with pytest.raises(ValueError, match=message):
        optframe.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, **{rule: value})
