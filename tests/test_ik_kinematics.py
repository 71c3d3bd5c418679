"""Arms and kinematics: every routine against an independent path, for every catalog robot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optframe.ik import Arm, Joint, get_robot, list_robots, robot_names
from optframe.ik.arm import wrap_angle

from support import random_serial_chain

ROBOTS = robot_names()
H = 1e-6


def rot(axis: str, t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    R = {"x": [[1, 0, 0], [0, c, -s], [0, s, c]], "z": [[c, -s, 0], [s, c, 0], [0, 0, 1]]}[axis]
    T = np.eye(4)
    T[:3, :3] = R
    return T


def trans(axis: str, d: float) -> np.ndarray:
    T = np.eye(4)
    T["xyz".index(axis), 3] = d
    return T


def fk_by_hand(arm: Arm, q: np.ndarray) -> np.ndarray:
    """Compose the elementary DH matrices one by one (no shared code with Arm)."""
    T = np.array(arm.base)
    for j, qi in zip(arm.joints, q, strict=True):
        theta = j.theta + (qi if j.revolute else 0.0)
        d = j.d + (0.0 if j.revolute else qi)
        if arm.convention == "standard":
            A = rot("z", theta) @ trans("z", d) @ trans("x", j.a) @ rot("x", j.alpha)
        else:
            A = rot("x", j.alpha) @ trans("x", j.a) @ rot("z", theta) @ trans("z", d)
        T = T @ A
    return T @ arm.tool


def configurations(arm: Arm, k: int, seed: int = 0) -> np.ndarray:
    return arm.random_configurations(np.random.default_rng(seed), k)


@pytest.mark.parametrize("name", ROBOTS)
def test_fk_matches_hand_composed_dh(name):
    arm = get_robot(name)
    Q = configurations(arm, 100)
    T = arm.fk(Q)
    assert T.shape == (100, 4, 4)
    expected = np.array([fk_by_hand(arm, q) for q in Q])
    np.testing.assert_allclose(T, expected, atol=1e-12)
    np.testing.assert_allclose(arm.fk(Q[3]), expected[3], atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobian_matches_numerical_fk(name):
    arm = get_robot(name)
    Q = configurations(arm, 100, seed=1)
    T, J = arm.fk_jacobian(Q)
    assert J.shape == (100, 6, arm.n)
    num = np.empty_like(J)
    for i in range(arm.n):
        dq = np.zeros(arm.n)
        dq[i] = H
        Tp, Tm = arm.fk(Q + dq), arm.fk(Q - dq)
        num[:, :3, i] = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * H)
        W = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * H) @ np.swapaxes(T[:, :3, :3], 1, 2)  # skew(omega)
        num[:, 3:, i] = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    np.testing.assert_allclose(J, num, atol=1e-8)
    np.testing.assert_allclose(arm.jacobian(Q[0]), J[0], atol=1e-14)


@pytest.mark.parametrize("name", ROBOTS)
def test_frames_end_in_the_tool_pose(name):
    arm = get_robot(name)
    Q = configurations(arm, 5, seed=2)
    F = arm.frames(Q)
    assert F.shape == (5, arm.n + 2, 4, 4)
    np.testing.assert_allclose(F[:, -1], arm.fk(Q), atol=1e-14)
    np.testing.assert_allclose(F[:, 0], np.broadcast_to(arm.base, (5, 4, 4)))


def test_paper_3r_pose_of_section_2_5():
    """Sec. 2.5: theta = (60, 70, 80) deg gives P_d and d_1, d_2, d_3 as printed (4 decimals)."""
    T = get_robot("general3r").fk(np.radians([60, 70, 80]))
    np.testing.assert_allclose(T[:3, 3], [0.0084, 2.2992, 1.2962], atol=5e-5)
    printed = np.array([[-0.6863, -0.5636, 0.4598], [0.4415, -0.8251, -0.3525], [0.578, -0.0389, 0.815]]).T
    np.testing.assert_allclose(T[:3, :3], printed, atol=5e-4)  # 0.578 and 0.815 have 3 decimals
    np.testing.assert_allclose(T[:3, :3][:, :2], printed[:, :2], atol=5e-5)


def test_paper_puma_pose_of_example_2():
    """Sec. 3.2 Example 2: theta = (15, ..., 65) deg gives the printed pose; x = 0.7353 is
    printed as 0.732 (the only entry off by more than the rounding)."""
    T = get_robot("puma560").fk(np.radians([15, 25, 35, 45, 55, 65]))
    assert round(T[0, 3], 4) == 0.7353
    np.testing.assert_allclose(T[1:3, 3], [0.386, 0.682], atol=5e-4)
    printed = np.array([[-0.727, 0.646, 0.233], [0.317, 0.014, 0.948], [0.610, 0.763, -0.215]]).T
    np.testing.assert_allclose(T[:3, :3], printed, atol=5e-4)


def test_puma_table_4_parameters_and_limits():
    arm = get_robot("puma560")
    assert [j.a for j in arm.joints] == [0.0, 0.432, 0.0, 0.0, 0.0, 0.0]
    assert [j.d for j in arm.joints] == [0.6604, 0.2, -0.0505, 0.432, 0.0, 0.0565]
    np.testing.assert_allclose(np.degrees([j.alpha for j in arm.joints]), [-90, 0, 90, -90, 90, 0])
    np.testing.assert_allclose(np.degrees(arm.lower), [-160, -225, -45, -110, -100, -266])
    np.testing.assert_allclose(np.degrees(arm.upper), [160, 45, 225, 170, 100, 266])
    three_r = get_robot("general3r")
    np.testing.assert_allclose(three_r.lower, -math.pi / 2)
    np.testing.assert_allclose(three_r.upper, math.pi)


def test_catalog_content():
    rows = {r["name"]: r for r in list_robots()}
    assert {"puma560", "general3r", "stanford", "ur5", "iiwa14", "panda"} <= set(rows)
    assert rows["stanford"]["joints"] == "RRPRRR"
    assert rows["iiwa14"]["dof"] == 7 and rows["panda"]["dof"] == 7
    assert rows["panda"]["convention"] == "modified"
    assert all(r["source"] for r in rows.values())
    # Known zero poses: iiwa straight up (0.36 + 0.42 + 0.40 + 0.126), UR5 and Panda flange.
    np.testing.assert_allclose(get_robot("iiwa14").fk(np.zeros(7))[:3, 3], [0, 0, 1.306], atol=1e-12)
    np.testing.assert_allclose(get_robot("ur5").fk(np.zeros(6))[:3, 3], [-0.81725, -0.19145, -0.005491], atol=1e-12)
    np.testing.assert_allclose(get_robot("panda").fk(np.zeros(7))[:3, 3], [0.088, 0, 0.926], atol=1e-12)


def test_unknown_robot_suggests():
    with pytest.raises(ValueError, match="puma560"):
        get_robot("puma56")


def test_prismatic_joint_moves_along_its_axis():
    arm = get_robot("stanford")
    q = configurations(arm, 1, seed=3)[0]
    T0 = arm.fk(q)
    q2 = q.copy()
    q2[2] += 0.1
    J = arm.jacobian(q)
    np.testing.assert_allclose(arm.fk(q2)[:3, 3] - T0[:3, 3], 0.1 * J[:3, 2], atol=1e-12)
    np.testing.assert_allclose(J[3:, 2], 0.0)
    np.testing.assert_allclose(arm.fk(q2)[:3, :3], T0[:3, :3], atol=1e-14)


def test_base_and_tool_transforms():
    base = np.eye(4)
    base[:3, 3] = [1, 2, 3]
    base[:3, :3] = rot("z", 0.3)[:3, :3]
    tool = trans("z", 0.2) @ rot("x", 0.4)
    joints = [Joint(a=0.5, alpha=0.3, d=0.1), Joint(a=0.4, d=0.2, kind="prismatic", theta=0.2), Joint(alpha=-1.0)]
    for convention in ("standard", "modified"):
        arm = Arm(joints, convention=convention, base=base, tool=tool, name="test")
        Q = configurations(arm, 20, seed=4)
        np.testing.assert_allclose(arm.fk(Q), [fk_by_hand(arm, q) for q in Q], atol=1e-12)


def test_bad_arms_and_shapes():
    with pytest.raises(ValueError):
        Arm([])
    with pytest.raises(ValueError):
        Joint(kind="spherical")
    with pytest.raises(ValueError):
        Joint(lower=1.0, upper=0.0)
    with pytest.raises(ValueError):
        Arm([Joint()], convention="craig")
    with pytest.raises(ValueError):
        Arm([Joint()], tool=np.diag([1.0, 1.0, -1.0, 1.0]))
    arm = get_robot("puma560")
    with pytest.raises(ValueError, match="shape"):
        arm.fk(np.zeros(5))
    assert not arm.lower.flags.writeable  # catalog arms are shared, so read-only


def test_limits_wrap_and_sampling():
    arm = get_robot("puma560")
    assert arm.within_limits(np.zeros(6))
    assert not arm.within_limits(np.radians([170, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(wrap_angle([math.pi, -math.pi, 3 * math.pi / 2]), [-math.pi, -math.pi, -math.pi / 2])
    lo, hi = get_robot("ur5").sample_box()  # +-360 deg joints: one turn suffices
    np.testing.assert_allclose(hi - lo, 2 * math.pi)
    free = arm.released()
    assert np.isinf(free.lower).all()
    lo, hi = free.sample_box()
    np.testing.assert_allclose(lo, -math.pi)
    Q = free.random_configurations(np.random.default_rng(0), 50)
    assert np.all((Q >= -math.pi) & (Q <= math.pi))


# ----------------------------------------------------------------- the general form
@pytest.mark.parametrize("name", ROBOTS)
def test_dh_arms_are_the_general_form(name):
    """The DH constructors fill the general form; evaluated in the other association
    (fixed first) the same chain gives the same FK and Jacobian to rounding."""
    arm = get_robot(name)
    ch = arm.chain
    assert ch.fixed.shape == (arm.n + 1, 4, 4) and ch.axis.shape == (arm.n, 3)
    np.testing.assert_array_equal(ch.axis, np.tile([0.0, 0.0, 1.0], (arm.n, 1)))
    np.testing.assert_array_equal(ch.fixed[0 if arm.convention == "standard" else -1], np.eye(4))
    general = Arm.from_chain(ch, base=arm.base, tool=arm.tool)
    assert general.convention == "general" and not general.motion_first
    Q = configurations(arm, 200, seed=4)
    T, J = arm.fk_jacobian(Q)
    Tg, Jg = general.fk_jacobian(Q)
    np.testing.assert_allclose(Tg, T, rtol=0, atol=1e-14)
    np.testing.assert_allclose(Jg, J, rtol=0, atol=1e-14)


def test_general_chain_with_offsets_and_prismatic_axes_against_composition():
    chain = random_serial_chain(7)
    fixed, axis, n = chain.fixed, chain.axis, len(chain.axis)
    arm = Arm.from_chain(chain)
    Q = configurations(arm, 20)
    for q, T in zip(Q, arm.fk(Q), strict=True):
        E = np.eye(4)
        for i in range(n):
            M = np.eye(4)
            v = q[i] + chain.offset[i]
            if chain.revolute[i]:
                K = np.array([[0, -axis[i, 2], axis[i, 1]], [axis[i, 2], 0, -axis[i, 0]], [-axis[i, 1], axis[i, 0], 0]])
                M[:3, :3] = np.eye(3) + math.sin(v) * K + (1 - math.cos(v)) * K @ K
            else:
                M[:3, 3] = v * axis[i]
            E = E @ fixed[i] @ M
        np.testing.assert_allclose(T, E @ fixed[n], atol=1e-12)
    released = arm.released()
    assert np.isinf(released.lower).all() and released.joints is None


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(axis=[[0, 0, 2.0]]), "is not a unit vector"),
        (dict(axis=np.zeros((0, 3))), "n >= 1"),
        (dict(fixed=np.array([np.eye(4)] * 3)), "needs 2 fixed transforms"),
        (dict(lower=[1.0], upper=[-1.0]), "bad limits"),
        (dict(offset=[math.nan]), "offsets must be finite"),
        (dict(fixed=np.array([np.eye(4), 2 * np.eye(4)])), "rigid transform"),
    ],
)
def test_serial_chain_rejects_bad_input(kw, message):
    from optframe.ik import SerialChain

    args = dict(fixed=np.array([np.eye(4)] * 2), axis=[[0, 0, 1.0]], revolute=[True]) | kw
    with pytest.raises(ValueError, match=message):
        SerialChain(**args)


def dh_matrices_written_out(arm: Arm, Q: np.ndarray) -> np.ndarray:
    """The DH matrices entry by entry, as the DH-row code before the general form computed them
    (cos/sin of the joint angle times the twist's, alpha's +-90 degree zeros exact), (n, k, 4, 4)."""
    k = Q.shape[0]
    A = np.zeros((arm.n, k, 4, 4))
    for i, j in enumerate(arm.joints):
        ca, sa = math.cos(j.alpha), math.sin(j.alpha)
        ca, sa = (0.0 if abs(ca) < 1e-15 else ca), (0.0 if abs(sa) < 1e-15 else sa)
        th = Q[:, i] + j.theta if j.revolute else np.full(k, j.theta)
        d = np.full(k, j.d) if j.revolute else Q[:, i] + j.d
        ct, st = np.cos(th), np.sin(th)
        a = A[i]
        if arm.convention == "standard":
            a[:, 0] = np.stack([ct, -(st * ca), st * sa, ct * j.a], axis=1)
            a[:, 1] = np.stack([st, ct * ca, -(ct * sa), st * j.a], axis=1)
            a[:, 2, 1], a[:, 2, 2], a[:, 2, 3] = sa, ca, d
        else:
            a[:, 0] = np.stack([ct, -st, np.zeros(k), np.full(k, j.a)], axis=1)
            a[:, 1] = np.stack([st * ca, ct * ca, np.full(k, -sa), d * -sa], axis=1)
            a[:, 2] = np.stack([st * sa, ct * sa, np.full(k, ca), d * ca], axis=1)
        a[:, 3, 3] = 1.0
    return A


@pytest.mark.parametrize("name", ROBOTS)
def test_dh_arms_on_the_general_form_are_bit_for_bit(name):
    """The general form evaluates a DH arm in the DH grouping, so its link matrices are the DH
    matrices exactly and FK is the same product (no rounding moved)."""
    arm = get_robot(name)
    Q = configurations(arm, 300, seed=9)
    A = dh_matrices_written_out(arm, Q)
    np.testing.assert_array_equal(arm.link_matrices(Q), A)
    F = np.broadcast_to(arm.base, (len(Q), 4, 4)).copy()
    for Ai in A:
        F = np.matmul(F, Ai)
    np.testing.assert_array_equal(arm.fk(Q), F @ arm.tool if not np.array_equal(arm.tool, np.eye(4)) else F)
