"""The IK objective: e (Eqs. 1-3), its gradient (Eqs. 16-17), residuals, the CCD hook, the judge."""

from __future__ import annotations

import math

import numpy as np
import pytest

import optframe
from optframe.ik import IKProblem, get_robot, make_target, robot_names
from optframe.ik.targets import rotation_angle

ROBOTS = robot_names()
MODES = [("squared", "paper"), ("squared", "frame"), ("norm", "paper"), ("norm", "frame")]
H = 1e-6


def problem(name: str, position: str = "squared", orientation: str = "paper", seed: int = 0, **kw) -> IKProblem:
    arm = get_robot(name)
    q = arm.random_configurations(np.random.default_rng(seed), 1)[0]
    return IKProblem(arm, make_target(joints=q, arm=arm), position=position, orientation=orientation, **kw)


def fd_gradient(f, X: np.ndarray) -> np.ndarray:
    G = np.empty(X.shape + np.shape(f(X[:1]))[1:])
    for i in range(X.shape[1]):
        d = np.zeros(X.shape[1])
        d[i] = H
        G[:, i] = (f(X + d) - f(X - d)) / (2 * H)
    return G


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("position,orientation", MODES)
def test_gradient_matches_finite_differences(name, position, orientation):
    p = problem(name, position, orientation, w_rot=0.7)
    X = p.arm.random_configurations(np.random.default_rng(1), 100)
    f, G = p.value_and_gradient(X)
    np.testing.assert_allclose(f, p.evaluate(X), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(G, p.gradient(X), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(G, fd_gradient(p.evaluate, X), atol=2e-7 * max(1.0, float(np.abs(G).max())))


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("orientation", ["paper", "frame"])
def test_residual_jacobian_matches_finite_differences(name, orientation):
    p = problem(name, "squared", orientation, w_rot=2.0)
    X = p.arm.random_configurations(np.random.default_rng(2), 100)
    r, J = p.residuals(X), p.residual_jacobian(X)
    assert r.shape == (100, 6 if orientation == "paper" else 12)
    np.testing.assert_allclose((r**2).sum(axis=1), p.evaluate(X), rtol=1e-12, atol=1e-14)
    num = np.swapaxes(fd_gradient(p.residuals, X), 1, 2)  # (k, m, n)
    np.testing.assert_allclose(J, num, atol=1e-7)


def test_objective_terms_by_hand():
    """Eqs. 1-3 evaluated directly from FK for both position and orientation forms."""
    p = problem("puma560")
    x = p.arm.random_configurations(np.random.default_rng(3), 1)[0]
    T = p.arm.fk(x)
    Pd, Rd = p.target.position, p.target.rotation
    dp = np.linalg.norm(Pd - T[:3, 3])
    do_paper = sum((Rd[:, j] @ T[:3, j] - 1.0) ** 2 for j in range(3))
    do_frame = sum(np.sum((Rd[:, j] - T[:3, j]) ** 2) for j in range(3))
    target = p.target
    assert IKProblem(p.arm, target, position="norm").evaluate(x) == pytest.approx(dp + do_paper)
    assert IKProblem(p.arm, target).evaluate(x) == pytest.approx(dp**2 + do_paper)
    assert IKProblem(p.arm, target, orientation="frame", w_rot=3).evaluate(x) == pytest.approx(dp**2 + 3 * do_frame)
    phi = rotation_angle(Rd, T[:3, :3])
    assert do_frame == pytest.approx(4 * (1 - math.cos(phi)))


def test_paper_orientation_term_is_quartic():
    """A rotation error of 0.3 deg costs only ~1e-9 in Eq. 2 (it is ~phi^4 / 2 or less), so e <= 1e-6
    does not bound the angle; the frame form is quadratic (2 phi^2)."""
    arm = get_robot("puma560")
    q = np.radians([15, 25, 35, 45, 55, 65])
    paper = IKProblem(arm, make_target(joints=q, arm=arm))
    frame = IKProblem(arm, make_target(joints=q, arm=arm), orientation="frame")
    x = q.copy()
    x[5] += math.radians(0.3)  # joint 6 turns the tool about its own z: position unchanged
    err = paper.errors(x)
    assert err.position < 1e-12 and err.rotation == pytest.approx(math.radians(0.3), rel=1e-9)
    assert paper.evaluate(x) < 1e-8
    assert frame.evaluate(x) == pytest.approx(2 * math.radians(0.3) ** 2, rel=1e-4)
    assert not paper.judge(x, paper.evaluate(x))


def test_judge_and_errors():
    p = problem("puma560", tol_pos=1e-6, tol_rot=1e-6)
    arm = p.arm
    x_star = arm.random_configurations(np.random.default_rng(0), 1)[0]  # made the target in problem()
    assert p.judge(x_star, 0.0)
    e = p.errors(x_star)
    assert e.position < 1e-12 and e.rotation < 1e-12 and e.inside_limits
    moved = x_star + 1e-4
    assert not p.judge(moved, 1e-20)  # fun is ignored
    assert not p.judge(np.full(6, np.nan), 0.0)
    outside = x_star.copy()
    outside[0] = arm.upper[0] + 0.1
    assert not p.errors(outside).inside_limits
    errs = p.errors(np.vstack([x_star, moved]))
    assert len(errs) == 2 and errs[0].ok() and not errs[1].ok()


def test_release_limits_gives_periodic_box():
    p = problem("puma560", release_limits=True)
    np.testing.assert_allclose(p.lower, -math.pi)
    np.testing.assert_allclose(p.upper, math.pi)
    assert p.periodic.all()
    s = problem("stanford", release_limits=True)
    assert list(s.periodic) == [True, True, False, True, True, True]
    assert s.lower[2] == pytest.approx(0.3048)
    assert not problem("puma560").periodic.any()


def test_norm_form_has_no_residuals():
    p = problem("puma560", position="norm")
    assert not p.has_residuals and p.has_gradient
    with pytest.raises(NotImplementedError):
        p.residuals(np.zeros(6))
    assert problem("puma560").has_residuals


@pytest.mark.parametrize("name", ["puma560", "stanford", "panda"])
def test_ccd_update_is_the_best_value_of_one_joint(name):
    """The closed form beats (or ties) a dense scan of the joint's range (frame orientation)."""
    p = problem(name, orientation="frame", w_rot=0.5, seed=5)
    rng = np.random.default_rng(6)
    for _ in range(5):
        x = p.arm.random_configurations(rng, 1)[0]
        for i in range(p.n):
            best = p.ccd_update(x, i)
            assert p.lower[i] <= best <= p.upper[i]
            y = x.copy()
            y[i] = best
            grid = np.repeat(x[None, :], 2001, axis=0)
            grid[:, i] = np.linspace(p.lower[i], p.upper[i], 2001)
            assert p.evaluate(y) <= p.evaluate(grid).min() + 1e-12


def test_ccd_update_at_a_solution_stays():
    arm = get_robot("puma560")
    q = np.radians([15, 25, 35, 45, 55, 65])
    p = IKProblem(arm, make_target(joints=q, arm=arm))
    for i in range(6):
        assert p.ccd_update(q, i) == pytest.approx(q[i], abs=1e-12)


def test_registry_family_and_describe():
    p = optframe.make_problem("ik:puma560")
    assert isinstance(p, IKProblem) and p.name == "ik:puma560"
    np.testing.assert_allclose(p.target.position[0], 0.73531, atol=1e-5)
    q = [0.1, 0.2, 0.3]
    p3 = optframe.make_problem(f"ik:general3r(joints={q}, orientation='frame')")
    assert p3.judge(np.array(q), 0.0)
    d = p3.describe()
    assert d["orientation"] == "frame" and d["arm"] == "general3r"
    with pytest.raises(ValueError):
        IKProblem("puma560", np.eye(4), orientation="quartic")
