"""Targets: parsing, projection of printed rotations, warnings and errors."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from optframe.ik import RotationError, RotationProjectionWarning, get_robot, make_target
from optframe.ik.targets import as_target, nearest_rotation, quaternion_to_rotation, rotation_angle

#: The paper's Example 2 rotation as printed (columns d_1, d_2, d_3, 3 decimals).
PRINTED = np.array([[-0.727, 0.646, 0.233], [0.317, 0.014, 0.948], [0.610, 0.763, -0.215]]).T


def exact_pose() -> np.ndarray:
    return get_robot("puma560").fk(np.radians([15, 25, 35, 45, 55, 65]))


def test_printed_rotation_is_projected_with_a_warning_that_says_how_far():
    with pytest.warns(RotationProjectionWarning, match=r"max \|R - R_nearest\| = [0-9.e-]+") as record:
        t = make_target(position=[0.732, 0.386, 0.682], rotation=PRINTED)
    assert "singular values" in str(record[0].message)
    R = t.rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert 1e-4 < t.deviation < 2e-3
    # The projection lands close to the exact rotation of theta = 15..65 deg.
    assert rotation_angle(exact_pose()[:3, :3], R) < 2e-3


def test_exact_rotation_is_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t = make_target(exact_pose())
    np.testing.assert_allclose(t.T, exact_pose(), atol=1e-15)
    assert t.deviation < 1e-12


def test_reflection_and_non_rotations_are_errors():
    with pytest.raises(RotationError, match="det"):
        make_target(position=[0, 0, 0], rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(RotationError, match="too far"):
        make_target(position=[0, 0, 0], rotation=np.diag([1.0, 1.3, 1.0]))
    with pytest.raises(RotationError, match="det"):
        make_target(position=[0, 0, 0], rotation=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape|3x3"):
        nearest_rotation(np.eye(2))


def test_position_rotation_forms():
    R = exact_pose()[:3, :3]
    p = [0.1, 0.2, 0.3]
    a = make_target(position=p, rotation=R)
    b = make_target(position=p, rotation=R.reshape(-1).tolist())  # 9 numbers, row by row
    np.testing.assert_allclose(a.T, b.T)
    np.testing.assert_allclose(a.position, p)
    c = make_target(position=p)
    np.testing.assert_allclose(c.rotation, np.eye(3))
    d = as_target((p, R))
    np.testing.assert_allclose(d.T, a.T)


def test_quaternion():
    half = math.pi / 8  # 45 deg about z
    t = make_target(position=[0, 0, 1], quaternion=[math.cos(half), 0, 0, math.sin(half)])
    c = math.cos(math.pi / 4)
    np.testing.assert_allclose(t.rotation, [[c, -c, 0], [c, c, 0], [0, 0, 1]], atol=1e-15)
    with pytest.warns(RotationProjectionWarning, match="normalised"):
        R, _ = quaternion_to_rotation([1.0, 0.0, 0.0, 0.001])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    with pytest.raises(RotationError):
        quaternion_to_rotation([0, 0, 0, 0])
    with pytest.raises(RotationError):
        quaternion_to_rotation([2.0, 0, 0, 0])
    with pytest.raises(ValueError):
        quaternion_to_rotation([1.0, 0, 0])


def test_joints_target_through_fk():
    arm = get_robot("puma560")
    t = make_target(joints=np.radians([15, 25, 35, 45, 55, 65]), arm=arm)
    np.testing.assert_allclose(t.T, exact_pose())
    assert not t.T.flags.writeable
    with pytest.raises(ValueError, match="arm"):
        make_target(joints=[0, 0, 0, 0, 0, 0])


def test_one_description_only():
    with pytest.raises(ValueError, match="exactly one"):
        make_target()
    with pytest.raises(ValueError, match="exactly one"):
        make_target(exact_pose(), position=[0, 0, 0])
    with pytest.raises(ValueError, match="go with position"):
        make_target(exact_pose(), rotation=np.eye(3))
    with pytest.raises(ValueError, match="not both"):
        make_target(position=[0, 0, 0], rotation=np.eye(3), quaternion=[1, 0, 0, 0])
    bad = exact_pose().copy()
    bad[3] = [0, 0, 1, 1]
    with pytest.raises(ValueError, match="last row"):
        make_target(bad)
    with pytest.raises(ValueError, match="position"):
        make_target(position=[0, 0])


def test_rotation_angle_is_accurate_near_zero():
    R = exact_pose()[:3, :3]
    for phi in (1e-12, 1e-9, 1e-6, 0.5, 3.0):
        c, s = math.cos(phi), math.sin(phi)
        Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        assert rotation_angle(R, R @ Rz) == pytest.approx(phi, rel=1e-6, abs=1e-15)
