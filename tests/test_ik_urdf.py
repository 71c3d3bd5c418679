"""URDF arms: the general form read from URDF, checked against independent paths.

* the catalog written as URDF and read back agrees with its DH path (FK and Jacobian, 1e-12);
* a hand-made URDF using what URDF allows (``tests/fixtures/odd_arm.urdf``) agrees with the
  same file composed by hand here (xml.etree + scipy rotations, no optframe or yourdfpy code);
* FK agrees with KDL (through pytracik, in the ``test`` extra) and with pinocchio (``pin``,
  optional) at random configurations, to 1e-10, on the catalog URDFs, the fixture and the
  manufacturers' descriptions of ``example-robot-data`` (optional: 131 MB) and ``rtb-data``
  (optional: 45 MB);
* the Jacobian agrees with finite differences of FK;
* bad URDFs get one-line errors naming what is wrong;
* IK on URDF arms: the judge, continuous joints, all solutions.
"""

from __future__ import annotations

import math
import pathlib
import site
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optframe.ik import Arm, get_robot, make_target, robot_names, solve_ik
from optframe.ik.cli import main as ik_main
from optframe.ik.urdf import URDFError, rpy_from_rotation
from optframe.registry import make_problem

pytest.importorskip("yourdfpy", reason="URDF support is the optional extra optframe[urdf]")

FIXTURE = pathlib.Path(__file__).parent / "fixtures" / "odd_arm.urdf"
H = 1e-6


def robots_dir() -> pathlib.Path | None:
    """example-robot-data's robots folder (a cmeel package: under site-packages/cmeel.prefix)."""
    for p in [*sys.path, *site.getsitepackages()]:
        d = pathlib.Path(p) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if d.is_dir():
            return d
    return None


#: Manufacturer descriptions of example-robot-data: (file, base link, tip link).
MANUFACTURER = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "world", "tool0"),
    "kinova_j2s6s200": ("kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector"),
    "z1": ("z1_description/urdf/z1.urdf", "world", "link06"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "world", "link_eef"),
}


#: Plain URDFs of rtb-data (the Robotics Toolbox's data, 45 MB; most of its robots are xacro).
RTB_DATA = {
    "kuka_iiwa14_r820": ("kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf", "base_link", "tool0"),
    "abb_irb140": ("abb_irb140_description/urdf/irb140.urdf", "base_link", "tool0"),
    "kuka_kr16": ("kuka_description/kuka_kr16/urdf/kr16_2.urdf", "base_link", "tool0"),
    "puma560": ("unimation_puma560_description/urdf/puma560_robot.urdf", "link1", "link7"),
}


def manufacturer(name: str) -> tuple[str, str, str]:
    if name in RTB_DATA:
        rtbdata = pytest.importorskip(
            "rtbdata", reason="rtb-data is not installed (optional: pip install 'optframe[robots]')"
        )
        file, base, tip = RTB_DATA[name]
        return str(pathlib.Path(rtbdata.__file__).parent / "xacro" / file), base, tip
    d = robots_dir()
    if d is None:
        pytest.skip("example-robot-data is not installed (optional: pip install 'optframe[robots]')")
    file, base, tip = MANUFACTURER[name]
    return str(d / file), base, tip


def configurations(arm: Arm, k: int, seed: int = 0) -> np.ndarray:
    return arm.random_configurations(np.random.default_rng(seed), k)


# ----------------------------------------------------------------- independent composition
def compose_by_hand(text: str, base: str, tip: str, q: np.ndarray) -> np.ndarray:
    """FK of a URDF chain from the XML alone: T = prod origin(xyz, rpy) . motion(axis, q)."""
    root = ET.fromstring(text)
    joints = {j.find("child").get("link"): j for j in root.findall("joint")}
    path, link = [], tip
    while link != base:
        path.append(joints[link])
        link = joints[link].find("parent").get("link")
    T, i = np.eye(4), 0
    for j in reversed(path):
        o = j.find("origin")
        xyz = [0.0, 0.0, 0.0] if o is None else [float(v) for v in o.get("xyz", "0 0 0").split()]
        rpy = [0.0, 0.0, 0.0] if o is None else [float(v) for v in o.get("rpy", "0 0 0").split()]
        origin = np.eye(4)
        origin[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, y, z: Rz Ry Rx
        origin[:3, 3] = xyz
        T = T @ origin
        if j.get("type") == "fixed":
            continue
        a = j.find("axis")
        u = np.array([1.0, 0.0, 0.0] if a is None else [float(v) for v in a.get("xyz").split()])
        u /= np.linalg.norm(u)
        M = np.eye(4)
        if j.get("type") == "prismatic":
            M[:3, 3] = q[i] * u
        else:
            M[:3, :3] = Rotation.from_rotvec(q[i] * u).as_matrix()
        T, i = T @ M, i + 1
    return T


# ----------------------------------------------------------------- the catalog as URDF
@pytest.mark.parametrize("name", robot_names())
def test_catalog_urdf_reproduces_the_dh_path(name):
    dh = get_robot(name)
    arm = Arm.from_urdf(dh.to_urdf(), base_link="world", tip_link="tool")
    assert arm.n == dh.n and np.array_equal(arm.revolute, dh.revolute)
    np.testing.assert_array_equal(arm.lower, dh.lower)
    Q = configurations(dh, 200)
    T, J = arm.fk_jacobian(Q)
    T0, J0 = dh.fk_jacobian(Q)
    np.testing.assert_allclose(T, T0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(J, J0, rtol=0, atol=1e-12)


def test_catalog_urdf_keeps_base_tool_and_offsets():
    base = make_target(position=[0.1, 0.2, 0.3], quaternion=np.array([0.9, 0.1, 0.3, 0.2]) / math.sqrt(0.95)).T
    dh = get_robot("stanford").replace(
        base=base, tool=make_target(position=[0, 0, 0.1], quaternion=[0.8, 0.0, 0.6, 0.0]).T
    )
    arm = Arm.from_urdf(dh.to_urdf(), base_link="world", tip_link="tool")
    Q = configurations(dh, 50)
    np.testing.assert_allclose(arm.fk(Q), dh.fk(Q), rtol=0, atol=1e-12)


def test_rpy_round_trip_including_gimbal_lock():
    rng = np.random.default_rng(0)
    rpys = list(rng.uniform(-math.pi, math.pi, (200, 3))) + [[0.3, math.pi / 2, -0.2], [1.0, -math.pi / 2, 0.5]]
    for rpy in rpys:
        R = Rotation.from_euler("xyz", rpy).as_matrix()
        back = Rotation.from_euler("xyz", rpy_from_rotation(R)).as_matrix()
        np.testing.assert_allclose(back, R, atol=1e-14)


# ----------------------------------------------------------------- a URDF that uses everything
def fixture_arm() -> Arm:
    return Arm.from_urdf(FIXTURE, base_link="world", tip_link="tcp")


def test_fixture_chain_and_joint_kinds():
    arm = fixture_arm()
    assert arm.joint_names == ("j1", "j2", "slide", "j4", "j5", "j6")
    assert arm.describe()["joints"] == "RRPRRR" and arm.convention == "urdf"
    assert math.isinf(arm.lower[3]) and math.isinf(arm.upper[3])  # continuous: no limits
    assert (arm.lower[2], arm.upper[2]) == (0.0, 0.25)
    np.testing.assert_allclose(arm.chain.axis[0], [0, 0, 1])  # "0 0 2", normalised
    np.testing.assert_allclose(arm.chain.axis[4], [1, 0, 0])  # no <axis>: URDF's default
    text = FIXTURE.read_text()
    assert np.allclose(Arm.from_urdf(text, base_link="world", tip_link="tcp").fk(np.zeros(6)), arm.fk(np.zeros(6)))


def test_fixture_fk_matches_the_file_composed_by_hand():
    arm, text = fixture_arm(), FIXTURE.read_text()
    Q = configurations(arm, 100)
    T = arm.fk(Q)
    for q, t in zip(Q, T, strict=True):
        np.testing.assert_allclose(t, compose_by_hand(text, "world", "tcp", q), rtol=0, atol=1e-12)
    mid = Arm.from_urdf(FIXTURE, base_link="l1", tip_link="l4")  # a sub-chain
    np.testing.assert_allclose(mid.fk(Q[0, 1:4]), compose_by_hand(text, "l1", "l4", Q[0, 1:4]), atol=1e-12)


@pytest.mark.parametrize("which", ["fixture", "panda"])
def test_jacobian_matches_finite_differences_of_fk(which):
    arm = fixture_arm() if which == "fixture" else Arm.from_urdf(get_robot("panda").to_urdf(), "world", "tool")
    Q = configurations(arm, 50, seed=1)
    T, J = arm.fk_jacobian(Q)
    num = np.empty_like(J)
    for i in range(arm.n):
        dq = np.zeros(arm.n)
        dq[i] = H
        Tp, Tm = arm.fk(Q + dq), arm.fk(Q - dq)
        num[:, :3, i] = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * H)
        W = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * H) @ np.swapaxes(T[:, :3, :3], 1, 2)
        num[:, 3:, i] = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    np.testing.assert_allclose(J, num, atol=1e-8)


# ----------------------------------------------------------------- independent libraries
def kdl_fk(text: str, base: str, tip: str, Q: np.ndarray) -> np.ndarray:
    pytracik = pytest.importorskip("pytracik", reason="KDL (pytracik) is in the test extra")
    solver = pytracik.TRAC_IK(base, tip, text, 0.005, 1e-6, pytracik.SolveType.Speed)
    assert pytracik.get_num_joints(solver) == Q.shape[1]
    return np.array([pytracik.fk(solver, q) for q in Q])


def pinocchio_fk(text: str, tip: str, names: tuple[str, ...], Q: np.ndarray) -> np.ndarray:
    pin = pytest.importorskip("pinocchio", reason="pinocchio (PyPI 'pin') is optional: pip install 'optframe[robots]'")
    model = pin.buildModelFromXML(text)
    data = model.createData()
    frame = model.getFrameId(tip, pin.FrameType.BODY)  # the link (a joint may share its name)
    out = []
    for q in Q:
        x = pin.neutral(model)
        for name, v in zip(names, q, strict=True):
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 2:  # continuous joints: (cos, sin)
                x[joint.idx_q : joint.idx_q + 2] = math.cos(v), math.sin(v)
            else:
                x[joint.idx_q] = v
        pin.framesForwardKinematics(model, data, x)
        out.append(data.oMf[frame].homogeneous)
    return np.array(out)


def _descriptions() -> list[str]:
    return (
        [f"catalog:{n}" for n in robot_names()]
        + ["fixture"]
        + [f"maker:{n}" for n in MANUFACTURER]
        + [f"maker:{n}" for n in RTB_DATA]
    )


def _load(which: str) -> tuple[str, str, str]:
    if which == "fixture":
        return FIXTURE.read_text(), "world", "tcp"
    kind, name = which.split(":")
    if kind == "catalog":
        return get_robot(name).to_urdf(), "world", "tool"
    path, base, tip = manufacturer(name)
    return pathlib.Path(path).read_text(), base, tip


@pytest.mark.parametrize("which", _descriptions())
def test_fk_matches_kdl(which):
    text, base, tip = _load(which)
    arm = Arm.from_urdf(text, base_link=base, tip_link=tip)
    Q = configurations(arm, 100, seed=2)
    np.testing.assert_allclose(arm.fk(Q), kdl_fk(text, base, tip, Q), rtol=0, atol=1e-10)


@pytest.mark.parametrize("which", _descriptions())
def test_fk_matches_pinocchio(which):
    text, base, tip = _load(which)
    arm = Arm.from_urdf(text, base_link=base, tip_link=tip)
    Q = configurations(arm, 100, seed=3)
    T = pinocchio_fk(text, tip, arm.joint_names, Q)
    if base != "world":  # pinocchio's frames are in the URDF root's frame
        root = pinocchio_fk(text, base, arm.joint_names, Q[:1])[0]
        T = np.linalg.inv(root) @ T
    np.testing.assert_allclose(arm.fk(Q), T, rtol=0, atol=1e-10)


# ----------------------------------------------------------------- bad URDFs: one line each
def _robot(body: str) -> str:
    return f'<robot name="bad"><link name="a"/><link name="b"/><link name="c"/>{body}</robot>'


def _joint(name, kind, parent, child, extra=""):
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 0 1"/>{limit}{extra}</joint>'
    )


CHAIN = _joint("j1", "revolute", "a", "b") + _joint("j2", "revolute", "b", "c")
BAD = {
    "mimic": (
        _joint("j1", "revolute", "a", "b") + _joint("j2", "revolute", "b", "c", '<mimic joint="j1"/>'),
        {},
        "joint 'j2' mimics 'j1': coupled joints are not supported",
    ),
    "floating": (
        _joint("j1", "floating", "a", "b") + _joint("j2", "revolute", "b", "c"),
        {},
        "joint 'j1' is floating: a serial chain takes revolute, continuous, prismatic and fixed joints",
    ),
    "planar": (_joint("j1", "revolute", "a", "b") + _joint("j2", "planar", "b", "c"), {}, "joint 'j2' is planar"),
    "missing tip": (CHAIN, {"tip_link": "cc"}, "tip_link: unknown link 'cc'; did you mean 'c'?"),
    "missing base": (CHAIN, {"base_link": "root"}, "base_link: unknown link 'root'"),
    "tip above base": (CHAIN, {"base_link": "b", "tip_link": "a"}, "tip link 'a' is not below base link 'b'"),
    "closed chain": (
        CHAIN + _joint("j3", "revolute", "a", "c"),
        {"tip_link": "c"},
        "closed chain: link 'c' is the child of joints 'j2' and 'j3'",
    ),
    "no limit": (
        _joint("j1", "revolute", "a", "b").replace('<limit lower="-1" upper="1" effort="1" velocity="1"/>', ""),
        {"base_link": "a", "tip_link": "b"},
        "joint 'j1' (revolute) has no <limit>",
    ),
    "empty range": (
        _joint("j1", "prismatic", "a", "b").replace('lower="-1" upper="1"', ""),
        {"base_link": "a", "tip_link": "b"},
        "joint 'j1' (prismatic) has the empty range [0, 0]",
    ),
    "zero axis": (
        _joint("j1", "revolute", "a", "b").replace('xyz="0 0 1"', 'xyz="0 0 0"'),
        {"base_link": "a", "tip_link": "b"},
        "joint 'j1' has the axis [0.0, 0.0, 0.0]",
    ),
    "only fixed": (
        _joint("j1", "fixed", "a", "b"),
        {"base_link": "a", "tip_link": "b"},
        "no moving joint between base link 'a'",
    ),
    "two leaves": (
        _joint("j1", "revolute", "a", "b") + _joint("j2", "revolute", "a", "c"),
        {},
        "give tip_link: the links below 'a' end in 2 leaves ['b', 'c']",
    ),
    "two roots": (_joint("j1", "revolute", "a", "b"), {}, "give base_link: the links ['a', 'c'] have no parent joint"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_urdf_gets_one_line_naming_it(case):
    body, kw, message = BAD[case]
    with pytest.raises(URDFError) as info:
        Arm.from_urdf(_robot(body), **kw)
    text = str(info.value)
    assert message in text and "\n" not in text, text


def test_unreadable_sources_get_one_line(tmp_path):
    with pytest.raises(URDFError, match="not well-formed XML"):
        Arm.from_urdf("<robot><link name='a'></robot>")
    with pytest.raises(URDFError, match="the root element is <sdf>"):
        Arm.from_urdf("<sdf/>")
    with pytest.raises(URDFError, match="does not exist"):
        Arm.from_urdf(tmp_path / "none.urdf")
    with pytest.raises(URDFError, match="continuous_limits must be two finite values"):
        Arm.from_urdf(FIXTURE, "world", "tcp", continuous_limits=(1.0, -1.0))


# ----------------------------------------------------------------- IK on URDF arms
def test_ik_on_the_fixture_judged_and_wrapped():
    arm = fixture_arm()
    rng = np.random.default_rng(4)
    for q in configurations(arm, 20, seed=5):
        res = solve_ik(arm, make_target(joints=q, arm=arm), seed=rng)
        assert res.success, res.message
        assert res.position_error <= 1e-6 and res.rotation_error <= 1e-6 and res.inside_limits
        assert -math.pi <= res.q[3] < math.pi  # the continuous joint, reported in one turn
        T = compose_by_hand(FIXTURE.read_text(), "world", "tcp", res.q)
        assert np.linalg.norm(T[:3, 3] - make_target(joints=q, arm=arm).T[:3, 3]) <= 1e-6


def test_continuous_limits_option_bounds_them():
    arm = Arm.from_urdf(FIXTURE, "world", "tcp", continuous_limits=(-1.0, 1.0))
    assert (arm.lower[3], arm.upper[3]) == (-1.0, 1.0)


def test_all_solutions_on_a_urdf_arm_and_refusal_when_redundant():
    puma = get_robot("puma560")
    arm = Arm.from_urdf(puma.to_urdf(), "world", "tool")
    q = np.radians([15, 25, 35, 45, 55, 65])
    res = solve_ik(arm, make_target(joints=q, arm=arm), seed=0, all_solutions=True, release_limits=True)
    ref = solve_ik(puma, make_target(joints=q, arm=puma), seed=0, all_solutions=True, release_limits=True)
    assert len(res.solutions) == len(ref.solutions) == 8
    panda = Arm.from_urdf(get_robot("panda").to_urdf(), "world", "tool")
    with pytest.raises(ValueError, match="panda has 7"):
        solve_ik(panda, make_target(joints=np.zeros(7), arm=panda), all_solutions=True)


def test_urdf_in_study_specs_and_the_cli(tmp_path, capsys):
    path = tmp_path / "puma.urdf"
    path.write_text(get_robot("puma560").to_urdf())
    problem = make_problem(f"ik:urdf(file='{path}', base='world', tip='tool', joints=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6])")
    assert problem.n == 6 and problem.judge(np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), 0.0)
    assert (
        ik_main(
            [
                "--urdf",
                str(path),
                "--base",
                "world",
                "--tip",
                "tool",
                "--from-joints",
                "15",
                "25",
                "35",
                "45",
                "55",
                "65",
                "--seed",
                "1",
            ]
        )
        == 0
    )
    assert "success" in capsys.readouterr().out
    assert ik_main(["--urdf", str(path), "--tip", "nope", "--pose", "0.5", "0", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "tip_link: unknown link 'nope'" in err and err.count("\n") == 1


def test_a_study_file_runs_ik_on_a_urdf(tmp_path):
    from optframe.studies import load_study, run_study

    path = tmp_path / "puma.urdf"
    path.write_text(get_robot("puma560").to_urdf())
    study = tmp_path / "study.toml"
    study.write_text(f"""
name = "urdf-study"
seed = 1
repetitions = 2
start = "uniform"
[stopping]
max_evals = 3000
[[algorithms]]
label = "lm"
spec = "lm"
[[problems]]
label = "puma as URDF"
spec = "ik:urdf(file='{path}', base='world', tip='tool', joints=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], orientation='frame')"
""")
    run = run_study(load_study(study), executor="serial", store=tmp_path / "s.sqlite", progress=False)
    assert (run.total, run.done, run.failed) == (2, 2, 0)


@pytest.mark.parametrize("which", [w for w in _descriptions() if w.startswith("maker:")])
def test_ik_on_manufacturer_descriptions(which):
    text, base, tip = _load(which)
    arm = Arm.from_urdf(text, base_link=base, tip_link=tip)
    for i, T in enumerate(arm.fk(configurations(arm, 10, seed=8))):
        res = solve_ik(arm, T, seed=i)
        assert res.success and res.position_error <= 1e-6 and res.rotation_error <= 1e-6 and res.inside_limits
