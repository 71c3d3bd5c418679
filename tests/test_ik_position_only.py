"""Position-only IK: reach a point with any orientation (objective, judge, solvers, CLI)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_ik_objective import fd_gradient

import optframe
from optframe.ik import IKProblem, get_robot, make_target, robot_names, solve_ik
from optframe.ik.cli import main as ik_main
from optframe.ik.engine import CompiledLM


def reachable(name: str, seed: int) -> tuple[object, np.ndarray, np.ndarray]:
    """An arm, a configuration inside its limits and the position it reaches."""
    arm = get_robot(name)
    q = arm.random_configurations(np.random.default_rng(seed), 1)[0]
    return arm, q, arm.fk(q[None, :])[0, :3, 3]


@pytest.mark.parametrize("name", robot_names())
def test_objective_is_the_squared_position_error_with_exact_derivatives(name):
    arm, _, P = reachable(name, 0)
    p = IKProblem(arm, make_target(position=P), position_only=True)
    X = arm.random_configurations(np.random.default_rng(1), 50)
    by_hand = ((arm.fk(X)[:, :3, 3] - P) ** 2).sum(axis=1)
    np.testing.assert_allclose(p.evaluate(X), by_hand, rtol=1e-13, atol=1e-15)
    G = p.gradient(X)
    np.testing.assert_allclose(G, fd_gradient(p.evaluate, X), atol=2e-7 * max(1.0, float(np.abs(G).max())))
    r, J = p.residuals(X), p.residual_jacobian(X)
    assert r.shape == (50, 3) and J.shape == (50, 3, arm.n)
    np.testing.assert_allclose(r, arm.fk(X)[:, :3, 3] - P, atol=1e-15)
    np.testing.assert_allclose(J, np.swapaxes(fd_gradient(p.residuals, X), 1, 2), atol=1e-7)


def test_judge_ignores_the_orientation_but_not_the_position():
    arm, q, P = reachable("puma560", 3)
    turned = make_target(position=P, quaternion=[0.0, 1.0, 0.0, 0.0])  # half a turn away from q's frame
    strict = IKProblem(arm, turned)
    loose = IKProblem(arm, turned, position_only=True)
    assert loose.judge(q, 0.0) and not strict.judge(q, 0.0)
    assert loose.errors(q).rotation > 1.0  # the angle is still reported
    moved = IKProblem(arm, make_target(position=P + [1e-3, 0, 0]), position_only=True)
    assert not moved.judge(q, 0.0)
    assert loose.describe()["position_only"] is True and loose.w_rot == 0.0 and math.isinf(loose.tol_rot)


def test_a_weight_on_the_missing_orientation_is_an_error():
    with pytest.raises(ValueError, match="w_rot=0.5 would be ignored"):
        IKProblem("puma560", make_target(position=[0.4, 0.2, 0.3]), position_only=True, w_rot=0.5)
    with pytest.raises(ValueError, match="non-negative"):
        CompiledLM(get_robot("puma560"), w_rot=-1.0)


@pytest.mark.parametrize("method", ["auto", "em>lm", "em-mdfp-ik"])
def test_solvers_reach_a_position_with_any_orientation(method):
    arm, _, P = reachable("puma560", 5)
    target = make_target(position=P, quaternion=[0.5, 0.5, -0.5, 0.5])  # an orientation it need not meet
    result = solve_ik(arm, target, method=method, seed=2, position_only=True)
    assert result.success, result.message
    assert result.position_error <= 1e-6 and np.isfinite(result.rotation_error)
    assert np.linalg.norm(arm.fk(result.q[None, :])[0, :3, 3] - P) <= 1e-6


def test_unreachable_position_is_a_result_not_an_error():
    result = solve_ik("puma560", make_target(position=[3.0, 0.0, 0.0]), seed=0, position_only=True, restarts=40)
    assert not result.success
    assert "(position only)" in result.message and result.position_error > 1.0


def test_all_solutions_of_a_three_joint_arm_and_a_clear_error_beyond():
    arm = get_robot("general3r")
    q = np.radians([60.0, 70.0, 80.0])
    P = arm.fk(q[None, :])[0, :3, 3]
    result = solve_ik(arm, make_target(position=P), seed=1, position_only=True, all_solutions=True)
    assert result.success and len(result.solutions) >= 2
    assert any(np.allclose(s.q, q, atol=1e-6) for s in result.solutions)
    for s in result.solutions:
        assert np.linalg.norm(arm.fk(s.q[None, :])[0, :3, 3] - P) <= 1e-6
    with pytest.raises(ValueError, match="at most 3 joints: puma560 has 6"):
        solve_ik("puma560", make_target(position=P), position_only=True, all_solutions=True)


def test_registry_spec_and_minimize_judge_position_only():
    arm, _, P = reachable("puma560", 7)
    spec = f"ik:puma560(xyz={[float(v) for v in P]}, position_only=True)"
    problem = optframe.make_problem(spec)
    assert problem.position_only
    result = optframe.minimize(problem, method="em>lm", seed=0, max_evals=5000)
    assert result.success


def test_cli_position_only(capsys):
    arm, _, P = reachable("puma560", 9)
    code = ik_main(["puma560", "--pose", *map(str, P), "--position-only", "--seed", "0", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"] and out["position_error_m"] <= 1e-6
    with pytest.raises(SystemExit) as stop:  # argparse: --position-only excludes --rot
        ik_main(["puma560", "--pose", "0.4", "0.2", "0.3", "--position-only", "--rot", *"100010001"])
    assert stop.value.code == 2
