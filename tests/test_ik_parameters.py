"""IK parameters that make no sense are refused with the value named (issue 14, items 4 and 5).

Before: ``optframe ik --tol-pos -1`` printed FAILURE "within -1 m" beside an error of 2e-16,
``--restarts 0`` was silently ignored (a batch of 8 starts ran anyway), and ``--all`` on a
7-joint arm printed a seed-dependent count of "distinct solutions".
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optframe.ik import IKProblem, IKSolver, get_robot, make_target, solve_ik
from optframe.ik.cli import main as ik_main
from optframe.registry import make_problem

PUMA_FROM = ["puma560", "--from-joints", "15", "25", "35", "45", "55", "65", "--seed", "1"]


def target():
    arm = get_robot("puma560")
    return make_target(joints=np.radians([15, 25, 35, 45, 55, 65]), arm=arm)


@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, math.inf, -math.inf, "tight", True])
def test_tol_pos_must_be_finite_and_positive(value):
    with pytest.raises(
        ValueError,
        match=f"tol_pos must be a finite positive number .*{value!r}"
        if not isinstance(value, str)
        else "tol_pos must be a positive number",
    ):
        solve_ik("puma560", target(), tol_pos=value, seed=0)


@pytest.mark.parametrize("value", [-1e-6, 0.0, math.nan, math.inf, 4.0])
def test_tol_rot_must_be_positive_and_at_most_pi(value):
    with pytest.raises(ValueError, match="tol_rot must be"):
        solve_ik("puma560", target(), tol_rot=value, seed=0)
    with pytest.raises(ValueError, match="tol_rot must be"):
        solve_ik("puma560", target(), tol_rot=value, seed=0, method="lm")


def test_position_only_ignores_tol_rot_as_documented():
    res = solve_ik("puma560", target(), tol_rot=-1.0, seed=0, position_only=True)
    assert res.success and math.isinf(res.tol_rot)


@pytest.mark.parametrize("value", [0, -3, 2.5, True, "8", 10**7])
@pytest.mark.parametrize("method", ["auto", "lm"])
def test_restarts_must_be_a_whole_number_from_one(value, method):
    with pytest.raises(ValueError, match=f"restarts must be a whole number from 1 to .*got {value!r}"):
        solve_ik("puma560", target(), restarts=value, seed=0, method=method)


def test_a_few_restarts_are_honoured_exactly():
    """The default method used a batch of 8 starts whatever ``restarts`` said."""
    unreachable = make_target(position=[5.0, 0.0, 0.0])
    for restarts in (1, 3, 8, 20):
        res = solve_ik("puma560", unreachable, restarts=restarts, seed=0)
        # Never more; fewer only when the stall rule (10 repeats of the closest pose) stops it.
        assert not res.success and (
            res.starts == restarts or (restarts > 10 and res.starts < restarts and "stall rule" in res.message)
        ), (restarts, res.starts)
        full = IKSolver("puma560", restarts=restarts, fail_repeat=0).solve(unreachable, seed=0)
        assert full.starts == restarts


@pytest.mark.parametrize(
    "kw", [dict(max_time=0), dict(max_time=-1.0), dict(max_time=math.nan), dict(max_evals=0), dict(max_evals=1.5)]
)
def test_time_and_budget_must_be_positive(kw):
    name = next(iter(kw))
    with pytest.raises(ValueError, match=name):
        solve_ik("puma560", target(), seed=0, method="lm", **kw)


@pytest.mark.parametrize(
    "kw",
    [
        dict(batch=0),
        dict(max_iter=0),
        dict(screen=-1),
        dict(patience=0),
        dict(fail_repeat=-1),
        dict(tol_pos=-1.0),
        dict(restarts=0),
    ],
)
def test_solver_options_must_be_sane(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        IKSolver("puma560", **kw)


def test_problem_tolerances_are_checked_in_study_specs():
    with pytest.raises(ValueError, match="tol_pos must be a finite positive number"):
        IKProblem("puma560", target(), tol_pos=-1)
    with pytest.raises(ValueError, match="tol_rot must be"):
        make_problem("ik:puma560(tol_rot=0)")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--tol-pos", "-1"], "tol_pos must be a finite positive number (m), got -1.0"),
        (["--tol-rot", "nan"], "tol_rot must be a finite positive number (rad), got nan"),
        (["--restarts", "0"], "restarts must be a whole number from 1 to 1e+06, got 0"),
    ],
)
def test_cli_refuses_nonsense_with_one_line(capsys, args, message):
    assert ik_main(PUMA_FROM + args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_cli_all_on_a_redundant_arm_is_refused(capsys):
    assert ik_main(["iiwa14", "--from-joints", "10", "20", "30", "40", "50", "60", "70", "--all", "--seed", "0"]) == 2
    err = capsys.readouterr().err
    assert "iiwa14 has 7, so a reachable pose has a continuum" in err and err.count("\n") == 1


@pytest.mark.parametrize("value", ["nan", "inf"])  # ("-inf" reads as an option to argparse)
def test_non_finite_joint_values_are_refused(capsys, value):
    """Before: a target FK'd from nan joints ran 400 starts and reported "no configuration evaluated"."""
    assert ik_main(["puma560", "--from-joints", value, "0", "0", "0", "0", "0"]) == 2
    assert "joint values must be finite" in capsys.readouterr().err
    with pytest.raises(ValueError, match="joint values must be finite"):
        make_target(joints=[float(value)] + [0.0] * 5, arm=get_robot("puma560"))
    with pytest.raises(ValueError, match="joint values must be finite"):
        make_target(joints=[-math.inf] + [0.0] * 5, arm=get_robot("puma560"))


def test_plot_to_a_folder_is_refused_before_solving(capsys, tmp_path):
    """Before: ``--plot DIR`` solved, then matplotlib wrote DIR.png beside the folder."""
    assert ik_main(PUMA_FROM + ["--plot", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert not (tmp_path.parent / (tmp_path.name + ".png")).exists()
    assert ik_main(PUMA_FROM + ["--plot", str(tmp_path / "no" / "arm.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
