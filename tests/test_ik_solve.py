"""solve_ik: success on random reachable targets, all solutions of Table 5, unreachable targets,
the evaluator-based methods, and the ``optframe ik`` command."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from optframe.ik import IKProblem, IKSolver, get_robot, make_target, solve_ik
from optframe.ik.arm import wrap_angle
from optframe.ik.cli import main as ik_main
from optframe.ik.cli import register
from optframe.ik.paper import (
    PUMA_JOINTS_DEG,
    PUMA_POSITION,
    PUMA_ROTATION,
    TABLE_5_DEG,
    THREE_R_POSITION,
    THREE_R_ROTATION,
)
from optframe.ik.solve import same_solution, within_arm_limits


def puma_targets(k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    arm = get_robot("puma560")
    Q = arm.lower + np.random.default_rng(seed).random((k, 6)) * (arm.upper - arm.lower)
    return Q, arm.fk(Q)


def table5_target():
    arm = get_robot("puma560")
    return make_target(joints=np.radians(PUMA_JOINTS_DEG), arm=arm)


def test_default_method_solves_random_reachable_puma_targets():
    """50 targets uniform in the joint limits, no initial guess: all solved, verified independently."""
    arm = get_robot("puma560")
    _, T = puma_targets(50)
    rng = np.random.default_rng(12345)  # not the targets' stream: a start must not be the answer
    for Ti in T:
        res = solve_ik(arm, Ti, seed=rng)
        assert res.success, res.message
        check = IKProblem(arm, Ti).errors(res.q)  # independent FK and error computation
        assert check.position <= 1e-6 and check.rotation <= 1e-6 and check.inside_limits
        assert res.position_error == pytest.approx(check.position, abs=1e-15)
        assert arm.within_limits(res.q)


@pytest.mark.parametrize("name", ["ur5", "stanford", "iiwa14", "panda"])
def test_default_method_on_other_robots(name):
    arm = get_robot(name)
    rng = np.random.default_rng(1)
    Q = arm.random_configurations(rng, 5)
    for q in Q:
        res = solve_ik(arm, make_target(joints=q, arm=arm), seed=rng)
        assert res.success, res.message
        assert res.position_error <= 1e-6 and res.rotation_error <= 1e-6 and res.inside_limits


def test_all_eight_solutions_of_table_5():
    res = solve_ik("puma560", table5_target(), seed=0, all_solutions=True, release_limits=True)
    assert res.success and len(res.solutions) == 8
    for s in res.solutions:
        assert s.position_error < 1e-9 and s.rotation_error < 1e-9 and s.inside_limits
    ours = np.array([s.q for s in res.solutions])
    for i, j in [(a, b) for a in range(8) for b in range(a)]:
        assert not same_solution(get_robot("puma560"), ours[i], ours[j])
    # Every row of Table 5 is within 0.2 deg of a solution found, except row 5.
    diffs = [np.degrees(np.abs(wrap_angle(ours - np.radians(row)))).max(axis=1).min() for row in TABLE_5_DEG]
    assert all(d < 0.2 for k, d in enumerate(diffs) if k != 4)
    assert diffs[4] > 2.0
    # Row 5 is no solution: millimetres and degrees off the exact target.
    err = IKProblem("puma560", table5_target()).errors(np.radians(TABLE_5_DEG[4]))
    assert err.position > 1e-3 and err.rotation > 0.01


def test_all_solutions_respect_limits_when_not_released():
    arm = get_robot("puma560")
    res = solve_ik(arm, table5_target(), seed=0, all_solutions=True, restarts=200)
    assert res.success
    assert 1 <= len(res.solutions) <= 8
    for s in res.solutions:
        assert arm.within_limits(s.q) and s.within_arm_limits
    released = solve_ik(arm, table5_target(), seed=0, all_solutions=True, release_limits=True)
    inside = [s for s in released.solutions if s.within_arm_limits]
    assert len(inside) == len(res.solutions)


def test_printed_paper_target_is_nearly_but_not_exactly_reachable():
    """The printed pose (x = 0.732, 3-decimal rotation) is 3 mm from the exact one; the PUMA still
    reaches it (6 joints, 6 constraints), with the warning about the projected rotation."""
    with pytest.warns(UserWarning, match="projected"):
        target = make_target(position=PUMA_POSITION, rotation=PUMA_ROTATION)
    res = solve_ik("puma560", target, seed=0, release_limits=True)
    assert res.success


def test_unreachable_target_is_a_failure_with_the_closest_pose():
    target = make_target(position=[2.0, 0.0, 0.0])
    res = solve_ik("puma560", target, seed=0, restarts=48)
    assert not res.success and res.solutions == []
    assert res.q is not None and np.all(np.isfinite(res.q))
    assert 1.0 < res.position_error < 1.5  # the workspace ends about 1.2 m short of the target
    assert "closest pose" in res.message and f"{res.starts} starts" in res.message and res.starts <= 48
    assert get_robot("puma560").within_limits(res.q)
    assert "FAILURE" in str(res)


def test_three_r_printed_target_is_not_exactly_reachable():
    """A 3-joint arm cannot meet a 6-constraint pose rounded to 4 decimals: failure, closest
    pose about 3e-5 m and 1e-5 rad away (a small-gradient point is not a success)."""
    with pytest.warns(UserWarning, match="projected"):
        target = make_target(position=THREE_R_POSITION, rotation=THREE_R_ROTATION)
    res = solve_ik("general3r", target, seed=0, restarts=40)
    assert not res.success
    assert res.position_error < 1e-4 and res.rotation_error < 1e-4
    np.testing.assert_allclose(np.degrees(res.q), [60, 70, 80], atol=0.01)


@pytest.mark.parametrize("name", ["iiwa14", "panda"])
@pytest.mark.parametrize("method", ["auto", "lm"])
def test_redundant_arm_all_solutions_is_refused(name, method):
    """Issue 14 item 5: a 7-joint arm reaches a pose in a continuum (the old code printed 74, 61
    or 76 "distinct solutions" depending on the seed): refused, naming the arm and its joints."""
    arm = get_robot(name)
    q = arm.random_configurations(np.random.default_rng(3), 1)[0]
    with pytest.raises(ValueError, match=f"at most 6 joints: {name} has 7, so a reachable pose has a continuum"):
        solve_ik(arm, make_target(joints=q, arm=arm), method=method, seed=0, all_solutions=True, restarts=48)
    with pytest.raises(ValueError, match="continuum"):
        IKSolver(arm).solve(make_target(joints=q, arm=arm), seed=0, all_solutions=True)
    assert solve_ik(arm, make_target(joints=q, arm=arm), seed=0).success  # one solution: fine


def test_solver_object_reuse_and_x0():
    solver = IKSolver("puma560")
    q = np.radians(PUMA_JOINTS_DEG)
    res = solver.solve(table5_target(), seed=1, x0=q + 0.01)
    assert res.success and np.abs(res.q - q).max() < 1e-3  # started next to it: converges to it
    assert res.starts == 1  # x0 is the first start, and it converged


@pytest.mark.parametrize("method", ["lm", "em(m=10, max_iter=10)>lm", "ccd(max_iter=200)>lm"])
def test_evaluator_based_methods(method):
    arm = get_robot("puma560")
    res = solve_ik(arm, table5_target(), method=method, seed=2, restarts=30)
    assert res.success, res.message
    assert res.method.startswith(method.split("(")[0])
    assert res.evaluations > 0


def test_evaluator_based_all_solutions():
    res = solve_ik(
        "puma560", table5_target(), method="lm", seed=0, restarts=60, all_solutions=True, release_limits=True
    )
    assert res.success and 2 <= len(res.solutions) <= 8
    for s in res.solutions:
        assert s.position_error <= 1e-6 and s.rotation_error <= 1e-6


def test_paper_objective_with_em_mdfp_reports_true_errors():
    res = solve_ik(
        "puma560", table5_target(), method="em-mdfp-ik", orientation="paper", seed=0, restarts=1, max_evals=5000
    )
    assert res.starts == 1
    assert math.isfinite(res.position_error) and math.isfinite(res.rotation_error)
    assert res.success == (res.position_error <= 1e-6 and res.rotation_error <= 1e-6)


def test_within_arm_limits_modulo_two_pi():
    arm = get_robot("puma560")
    q = np.radians([15, 25, 35, 45, 55, 65])
    assert within_arm_limits(arm, q)[0]
    q2 = q.copy()
    q2[1] = math.radians(25 - 360)
    assert within_arm_limits(arm, q2)[0] and not arm.within_limits(q2)
    q3 = q.copy()
    q3[4] = math.radians(120)
    assert not within_arm_limits(arm, q3)[0]


# ----------------------------------------------------------------------------- CLI
def test_cli_register_adds_ik_command():
    parser = argparse.ArgumentParser(prog="optframe")
    sub = parser.add_subparsers(dest="command")
    register(sub)
    args = parser.parse_args(["ik", "puma560", "--from-joints", "15", "25", "35", "45", "55", "65", "--seed", "0"])
    assert args.func(args) == 0


def test_cli_prints_degrees_and_errors(capsys):
    assert (
        ik_main(
            ["puma560", "--from-joints", "15", "25", "35", "45", "55", "65", "--all", "--release-limits", "--seed", "0"]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "8 distinct solution(s)" in out
    assert "45.0000" in out and "pos err" in out and "rot err" in out


def test_cli_pose_with_rotation_json_and_plot(tmp_path, capsys):
    png = tmp_path / "arm.png"
    rot = [str(v) for v in PUMA_ROTATION.reshape(-1)]
    with pytest.warns(UserWarning):
        code = ik_main(
            [
                "puma560",
                "--pose",
                "0.7353",
                "0.386",
                "0.682",
                "--rot",
                *rot,
                "--seed",
                "0",
                "--release-limits",
                "--json",
                "--plot",
                str(png),
            ]
        )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["success"] and data["position_error_m"] <= 1e-6
    assert png.exists() and png.stat().st_size > 1000


def test_cli_quaternion_unreachable_and_errors(capsys):
    assert (
        ik_main(["puma560", "--pose", "3", "0", "0", "--quat", "1", "0", "0", "0", "--seed", "0", "--restarts", "16"])
        == 1
    )
    assert "FAILURE" in capsys.readouterr().out
    assert ik_main(["puma560"]) == 2
    assert ik_main(["puma560", "--from-joints", "1", "2"]) == 2
    assert ik_main(["--list"]) == 0
    assert "puma560" in capsys.readouterr().out
