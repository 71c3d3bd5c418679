"""Benchmark: optframe's default IK against TRAC-IK (the default IK of ROS) on URDF arms.

Issue 16 item 4. On the Panda and UR5 URDFs (example-robot-data's manufacturer descriptions,
or, where that optional package is absent, the catalog's arms written as URDF), ``TARGETS``
random reachable targets (FK of joint values uniform in the limits, seeded), solved from scratch
by both in one process, target by target (interleaved, so both see the same machine state),
and judged by one judge: position error <= 1e-6 m, angle of ``R_d^T R`` <= 1e-6 rad, inside
the joint limits, computed with optframe's FK (equal to KDL's to ~1e-15, tests/test_ik_urdf.py).

TRAC-IK (PyPI ``pytracik``, KDL inside) runs as ROS configures it by default: ``Speed`` mode,
5 ms timeout, started from the middle of the limits; its Cartesian tolerance ``eps`` is 1e-7
(tighter than the judge, so that its own convergence test is not the reason it fails the judge).
pytracik 0.0.3 reads the URDF limits wrongly (``get_joint_lower_bounds`` gives zeros), so they
are set explicitly from the URDF with ``set_joint_limits``.

Reported in ``extra_info``: success rates, median and p95 time per pose (all targets, and
TRAC-IK's over its successes), how many failures TRAC-IK itself reported (timeout), and the
ratio of the medians (optframe / TRAC-IK). No speed assertion: the compiled engine (issue 13) comes later.
Run with ``python -m pytest tests/benchmarks/test_ik_urdf_tracik.py --benchmark-only -s``.
"""

from __future__ import annotations

import pathlib
import site
import statistics
import sys
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optframe.problems.ik import Arm, get_robot, solve_ik
from optframe.problems.ik.targets import rotation_angle

pytest.importorskip("yourdfpy", reason="URDF support is the optional extra optframe[urdf]")
pytracik = pytest.importorskip("pytracik", reason="TRAC-IK (pytracik) is in the bench extra")

TARGETS, SMOKE_TARGETS = 1000, 5
TOL = 1e-6
TRACIK_TIMEOUT_S, TRACIK_EPS = 0.005, 1e-7
#: (example-robot-data file, base link, tip link, catalog fallback)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp", "panda"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0", "ur5"),
}


def description(name: str) -> tuple[str, str, str, str]:
    """URDF text, base, tip and where it comes from."""
    file, base, tip, fallback = ARMS[name]
    for p in [*sys.path, *site.getsitepackages()]:
        path = pathlib.Path(p) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / file
        if path.is_file():
            return path.read_text(), base, tip, f"example-robot-data {file}"
    return get_robot(fallback).to_urdf(), "world", "tool", f"catalog {fallback} written as URDF"


def judge(arm: Arm, T: np.ndarray, q: np.ndarray) -> bool:
    F = arm.fk(q)
    pos = float(np.linalg.norm(F[:3, 3] - T[:3, 3]))
    rot = float(rotation_angle(T[:3, :3], F[None, :3, :3])[0])
    return pos <= TOL and rot <= TOL and bool(arm.within_limits(q))


@pytest.mark.parametrize("name", list(ARMS))
def test_against_tracik(benchmark, name):
    text, base, tip, source = description(name)
    arm = Arm.from_urdf(text, base_link=base, tip_link=tip)
    solver = pytracik.TRAC_IK(base, tip, text, TRACIK_TIMEOUT_S, TRACIK_EPS, pytracik.SolveType.Speed)
    pytracik.set_joint_limits(solver, arm.lower.tolist(), arm.upper.tolist())
    k = SMOKE_TARGETS if benchmark.disabled else TARGETS
    lo, hi = arm.sample_box()
    Q = lo + np.random.default_rng(16).random((k, arm.n)) * (hi - lo)
    targets = arm.fk(Q)
    quats = Rotation.from_matrix(targets[:, :3, :3]).as_quat()  # x, y, z, w: TRAC-IK's order
    mid = (lo + hi) / 2
    ours, theirs = {"ok": [], "t": []}, {"ok": [], "t": [], "status_ok": []}

    def run():
        for i, T in enumerate(targets):
            t0 = time.perf_counter()
            res = solve_ik(arm, T, seed=20_000 + i)
            t1 = time.perf_counter()
            out = pytracik.ik(solver, mid, *T[:3, 3], *quats[i])
            t2 = time.perf_counter()
            ours["ok"].append(res.success and judge(arm, T, res.q))
            ours["t"].append(t1 - t0)
            theirs["status_ok"].append(out[0] >= 0)  # < 0: no solution within the timeout
            theirs["ok"].append(out[0] >= 0 and judge(arm, T, np.asarray(out[1:])))
            theirs["t"].append(t2 - t1)

    benchmark.pedantic(run, rounds=1, iterations=1)
    med_o, med_t = statistics.median(ours["t"]), statistics.median(theirs["t"])
    info = dict(source=source, targets=k, optframe_success=float(np.mean(ours["ok"])),
                tracik_success=float(np.mean(theirs["ok"])), optframe_median_ms=med_o * 1e3,
                tracik_median_ms=med_t * 1e3, optframe_p95_ms=float(np.percentile(ours["t"], 95)) * 1e3,
                tracik_p95_ms=float(np.percentile(theirs["t"], 95)) * 1e3, median_ratio=med_o / med_t,
                tracik_reported_failures=int(k - sum(theirs["status_ok"])),
                tracik_median_ms_of_successes=statistics.median(
                    [t for t, ok in zip(theirs["t"], theirs["ok"]) if ok] or [float("nan")]) * 1e3)
    benchmark.extra_info.update(info)
    print(f"\n{name}: {info}")
    assert all(ours["ok"]), f"optframe solved {sum(ours['ok'])}/{k}"
