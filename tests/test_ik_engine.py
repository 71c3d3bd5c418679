"""The compiled IK engine (issue 13): kernels against the numpy reference of Arm, the solve's
determinism, polish, the stall rule, the saturation rule and the batch API."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from optframe.ik import (
    Arm,
    get_robot,
    make_target,
    robot_names,
    solve_ik,
    solve_ik_batch,
)
from optframe.ik.arm import wrap_angle
from optframe.ik.engine import STALL_RULE, CompiledLM, fk_many, jacobian_many
from optframe.ik.paper import PUMA_JOINTS_DEG
from optframe.ik.targets import rotation_angle

from support import random_mixed_chain, random_serial_chain


def general_arm(seed: int = 7) -> Arm:
    """5 joints (revolute and prismatic) about random axes, random fixed transforms, offsets,
    limits, a base and a tool: the general form with nothing special about it."""
    chain = random_serial_chain(seed)
    base, tool = np.eye(4), np.eye(4)
    base[:3, 3], tool[:3, 3] = [0.1, -0.2, 0.3], [0.0, 0.05, 0.12]
    return Arm.from_chain(chain, base=base, tool=tool, name="general5")


ARMS = robot_names() + ["general5", "puma560-modified-tool"]


def arm_named(name: str) -> Arm:
    if name == "general5":
        return general_arm()
    if name == "puma560-modified-tool":  # modified DH (the fixed-first grouping) with a tool and a base
        puma = get_robot("puma560")
        tool = np.eye(4)
        tool[:3, 3] = [0.0, 0.0, 0.1]
        return Arm.modified_dh(puma.joints, tool=tool, base=tool, name=name)
    return get_robot(name)


@pytest.mark.parametrize("name", ARMS)
def test_kernels_match_the_numpy_reference(name):
    arm = arm_named(name)
    engine = CompiledLM(arm)
    Q = arm.random_configurations(np.random.default_rng(1), 50)
    T, J = arm.fk_jacobian(Q)
    np.testing.assert_allclose(fk_many(engine.K, Q), T, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jacobian_many(engine.K, Q), J, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["general5", "stanford"])
def test_kernel_jacobian_against_finite_differences(name):
    """Linear rows: the derivative of the tool position; angular rows: vee(dR R^T)."""
    arm = arm_named(name)
    engine = CompiledLM(arm)
    q = arm.random_configurations(np.random.default_rng(2), 1)
    J = jacobian_many(engine.K, q)[0]
    h = 1e-6
    for i in range(arm.n):
        dq = np.zeros((1, arm.n))
        dq[0, i] = h
        Tp, Tm = fk_many(engine.K, q + dq)[0], fk_many(engine.K, q - dq)[0]
        np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ fk_many(engine.K, q)[0][:3, :3].T
        np.testing.assert_allclose(J[3:, i], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


@pytest.mark.parametrize("name", ARMS)
def test_solves_and_polishes_every_arm(name):
    arm = arm_named(name)
    Q = arm.random_configurations(np.random.default_rng(3), 8)
    for i, T in enumerate(arm.fk(Q)):
        res = solve_ik(arm, T, seed=i)
        assert res.success, (name, i, res.message)
        # Polish: driven to 1e-10 (the judge is the arm's numpy FK, not the engine's).
        F = arm.fk(res.q)
        assert np.linalg.norm(F[:3, 3] - T[:3, 3]) <= 1e-10 * max(1.0, arm.reach())
        assert res.position_error <= 1e-10 and res.rotation_error <= 1e-10, (res.position_error, res.rotation_error)
        assert arm.within_limits(res.q)


def test_same_seed_same_result_and_other_seeds_differ():
    arm = get_robot("puma560")
    T = arm.fk(arm.random_configurations(np.random.default_rng(4), 1)[0])
    a, b = solve_ik(arm, T, seed=5), solve_ik(arm, T, seed=5)
    np.testing.assert_array_equal(a.q, b.q)
    assert (a.starts, a.iterations) == (b.starts, b.iterations)
    g1, g2 = solve_ik(arm, T, seed=np.random.default_rng(9)), solve_ik(arm, T, seed=np.random.default_rng(9))
    np.testing.assert_array_equal(g1.q, g2.q)
    qs = {tuple(np.round(solve_ik(arm, T, seed=s).q, 6)) for s in range(12)}
    assert len(qs) > 1  # the seed matters: several of the 8 solutions come up


def test_the_stall_rule_rarely_gives_up_on_a_reachable_target():
    # 10,000 reachable targets (FK of random configurations) on 100 random 5-joint chains: a
    # false "unreachable" needs 20 stalled starts at one nonzero local minimum, no start having
    # found the solution's basin. Measured: 5 of 10,000 with fail_repeat = 20, 14 with 10.
    failures = 0
    for seed in range(100):
        arm = Arm.from_chain(random_mixed_chain(seed))
        engine = CompiledLM(arm)
        targets = arm.fk(arm.random_configurations(np.random.default_rng(seed), 100))
        failures += sum(not engine.solve(T, i).solutions for i, T in enumerate(targets))
    assert failures <= 6


def test_unreachable_target_fails_fast_by_the_stall_rule():
    arm = get_robot("puma560")
    res = solve_ik(arm, make_target(position=[2.0, 0.0, 0.0]), seed=0)
    assert not res.success and "stall rule" in res.message
    assert res.starts < 100  # of the 400 allowed (the rule needs 20 stalled starts at the lowest residual)
    assert 1.0 < res.position_error < 1.5 and arm.within_limits(res.q)
    engine = CompiledLM(arm)
    out = engine.solve(make_target(position=[2.0, 0.0, 0.0]).T, 0)
    assert out.reason == STALL_RULE and not out.solutions
    off = CompiledLM(arm, fail_repeat=0).solve(make_target(position=[2.0, 0.0, 0.0]).T, 0, max_starts=60)
    assert off.starts == 60  # the rule switched off: every start runs


def test_all_solutions_match_the_closed_form_count():
    """PUMA 560: 8 solutions of a generic pose with the limits released; with the limits on,
    exactly those of the 8 that lie inside the limits (modulo 2 pi)."""
    arm = get_robot("puma560")
    rng = np.random.default_rng(6)
    for k, q in enumerate([np.radians(PUMA_JOINTS_DEG)] + list(arm.random_configurations(rng, 4))):
        T = arm.fk(q)
        free = solve_ik(arm, T, seed=k, all_solutions=True, release_limits=True)
        assert len(free.solutions) == 8, (k, free.message)
        assert all(s.position_error < 1e-9 and s.rotation_error < 1e-9 for s in free.solutions)
        on = solve_ik(arm, T, seed=100 + k, all_solutions=True)  # another run than the reference
        expected = sum(bool(s.within_arm_limits) for s in free.solutions)
        assert len(on.solutions) == expected, (k, len(on.solutions), expected)
        assert all(arm.within_limits(s.q) for s in on.solutions)
        # Nothing missed by the released-then-filtered search: the saturation rule with the limits
        # on (no known count) finds no solution it lacks.
        sat = solve_ik(arm.replace(max_solutions=None), T, seed=k, all_solutions=True)
        for s in sat.solutions:
            assert any(np.abs(wrap_angle(s.q - o.q)).max() < 1e-4 for o in on.solutions)


def test_all_solutions_stop_by_saturation_when_the_count_is_unknown():
    arm = get_robot("puma560")
    unknown = arm.replace(max_solutions=None)
    T = arm.fk(np.radians(PUMA_JOINTS_DEG))
    res = solve_ik(unknown, T, seed=1, all_solutions=True, release_limits=True)
    assert len(res.solutions) == 8 and res.starts < 400


def test_many_targets_in_one_call():
    arm = get_robot("ur5")
    Q = arm.random_configurations(np.random.default_rng(8), 40)
    T = arm.fk(Q)
    T[7] = make_target(position=[5.0, 0.0, 0.0]).T  # one unreachable target among them
    res = solve_ik(arm, T, seed=3)
    assert res.q.shape == (40, 6) and res.success.shape == (40,)
    assert res.success.sum() == 39 and not res.success[7]
    assert res.position_error[7] > 3.0 and np.isfinite(res.q[7]).all()
    ok = res.success
    assert res.position_error[ok].max() <= 1e-10 and res.rotation_error[ok].max() <= 1e-10
    # Each row is what a single solve with that target's stream gives; the same seed repeats.
    again = solve_ik_batch(arm, T, seed=3)
    np.testing.assert_array_equal(again.q, res.q)
    assert "39/40 targets solved" in str(res)


def test_batch_does_not_depend_on_the_thread_count():
    arm = get_robot("puma560")
    T = arm.fk(arm.random_configurations(np.random.default_rng(9), 64))
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = solve_ik_batch(arm, T, seed=11)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = solve_ik_batch(arm, T, seed=11)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(one.q, two.q)
    np.testing.assert_array_equal(one.starts, two.starts)
    np.testing.assert_array_equal(one.iterations, two.iterations)
    assert one.success.all()


@pytest.mark.parametrize("name", ["puma560", "general5"])
def test_batch_errors_are_those_of_the_returned_configurations(name):
    """The batch reports the engine's errors at a solution and the numpy FK's at a closest
    pose: both agree with the numpy FK of the returned ``q`` (an unreachable target included)."""
    arm = arm_named(name)
    T = arm.fk(arm.random_configurations(np.random.default_rng(4), 12))
    T[5] = make_target(position=[9.0, 0.0, 0.0]).T  # out of reach
    res = solve_ik_batch(arm, T, seed=2, restarts=40)
    F = arm.fk(res.q)
    pos = np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=1)
    rot = rotation_angle(T[:, :3, :3], F[:, :3, :3])
    assert not res.success[5] and res.position_error[5] > 1.0
    np.testing.assert_allclose(res.position_error, pos, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.rotation_error, rot, rtol=1e-9, atol=1e-12)
    assert res.success.sum() == 11


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((0, 4, 4)), r"shape \(k, 4, 4\) with k >= 1"),
        (np.full((2, 4, 4), math.nan), "target 0 of 2: non-finite"),
        (np.array([np.eye(4), 2 * np.eye(4)]), "target 1 of 2: no rigid transform"),
    ],
)
def test_bad_batches_are_one_line_errors(bad, message):
    with pytest.raises(ValueError, match=message):
        solve_ik_batch("puma560", bad)


def test_batch_refuses_options_it_does_not_take():
    T = np.array([np.eye(4)])
    with pytest.raises(ValueError, match="method='auto'"):
        solve_ik("puma560", T, method="lm")
    with pytest.raises(ValueError, match="without all_solutions"):
        solve_ik("puma560", T, all_solutions=True)


def test_released_limits_wrap_revolute_joints():
    arm = get_robot("puma560")
    T = arm.fk(np.radians(PUMA_JOINTS_DEG))
    res = solve_ik(arm, T, seed=0, release_limits=True)
    assert res.success and np.all(np.abs(wrap_angle(res.q) - res.q) < 1e-12)


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_analytic_method_rechecked_by_fk(name):
    pytest.importorskip("eaik", reason="EAIK is optional: pip install 'optframe[ik]'")
    arm = get_robot(name)
    for k, q in enumerate(arm.random_configurations(np.random.default_rng(12), 4)):
        T = arm.fk(q)
        res = solve_ik(arm, T, method="analytic", release_limits=True)
        assert res.success and res.method == "analytic"
        assert 1 <= len(res.solutions) <= 8, (k, res.message)  # (some poses have 4 real solutions)
        for s in res.solutions:
            assert s.position_error <= 1e-6 and s.rotation_error <= 1e-6
        free = solve_ik(arm, T, seed=k, all_solutions=True, release_limits=True)
        assert len(free.solutions) == len(res.solutions), k  # the numerical search finds them all
        for s in free.solutions:  # and every one of them is one of the closed form's
            assert any(np.abs(wrap_angle(s.q - o.q)).max() < 1e-4 for o in res.solutions)
        on = solve_ik(arm, T, method="analytic")
        assert all(arm.within_limits(s.q) for s in on.solutions)


def test_analytic_method_refuses_arms_it_cannot_solve():
    pytest.importorskip("eaik", reason="EAIK is optional: pip install 'optframe[ik]'")
    with pytest.raises(ValueError, match="standard-DH arm of revolute joints; stanford is RRPRRR"):
        solve_ik("stanford", np.eye(4), method="analytic")


def test_an_arm_solved_once_is_freed_with_its_cached_solvers():
    # The solver cache must not keep arms alive (a solver holds its arm).
    import gc
    import weakref

    arm = get_robot("puma560").released()  # a fresh Arm object, not the catalog's shared one
    solve_ik(arm, arm.fk(np.zeros(arm.n)), seed=0)
    ref = weakref.ref(arm)
    del arm
    gc.collect()
    assert ref() is None
