"""Benchmark: optframe's default IK against TRAC-IK (the default IK of ROS) on URDF arms.

Issue 16 item 4. On the Panda and UR5 URDFs (example-robot-data's manufacturer descriptions,
or, where that optional package is absent, the catalog's arms written as URDF), ``TARGETS``
random reachable targets (FK of joint values uniform in the limits, seeded), solved from scratch
by both in one process, and judged by one judge: position error <= 1e-6 m, angle of ``R_d^T R`` <= 1e-6 rad, inside
the joint limits, computed with optframe's FK (equal to KDL's to ~1e-15, tests/test_ik_urdf.py).

TRAC-IK (PyPI ``pytracik``, KDL inside) runs as ROS configures it by default: ``Speed`` mode,
5 ms timeout (and again with 50 ms: its timeout is wall time, so on a loaded machine it fails
more), started from the middle of the limits; its Cartesian tolerance ``eps`` is 1e-7
(tighter than the judge, so that its own convergence test is not the reason it fails the judge).
pytracik 0.0.3 reads the URDF limits wrongly (``get_joint_lower_bounds`` gives zeros), so they
are set explicitly from the URDF with ``set_joint_limits``.

Reported in ``extra_info``: success rates, median and p95 time per pose (all targets, and
TRAC-IK's over its successes), how many failures TRAC-IK itself reported (timeout), and the
ratio of the medians (optframe / TRAC-IK). No speed assertion: the compiled engine (issue 13) comes later.
Run with ``python -m pytest tests/benchmarks/test_ik_urdf_tracik.py --benchmark-only -s``.
"""

from __future__ import annotations

import math
import pathlib
import site
import sys
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from optframe.ik import Arm, get_robot, solve_ik
from optframe.ik.targets import rotation_angle

# The phases run one after the other, not target by target: interleaved with optframe's solves,
# TRAC-IK (two solver threads) measured 2-5x slower on this 2-core machine (median 2.2-2.9 ms
# against 0.2-0.7 ms alone); OPENBLAS_NUM_THREADS=1 halved that, so spinning BLAS worker
# threads taking the second core are the likely cause.

pytest.importorskip("yourdfpy", reason="URDF support is the optional extra optframe[urdf]")
pytracik = pytest.importorskip("pytracik", reason="TRAC-IK (pytracik) is in the bench extra")

TARGETS, SMOKE_TARGETS = 1000, 5
TOL = 1e-6
#: ROS's default timeout first (the ratio uses it), then a generous one (what load costs it).
TRACIK_TIMEOUTS_S, TRACIK_EPS = (0.005, 0.05), 1e-7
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


def tracik_run(arm: Arm, text: str, base: str, tip: str, targets: np.ndarray, timeout: float) -> dict[str, list]:
    solver = pytracik.TRAC_IK(base, tip, text, timeout, TRACIK_EPS, pytracik.SolveType.Speed)
    pytracik.set_joint_limits(solver, arm.lower.tolist(), arm.upper.tolist())
    quats = Rotation.from_matrix(targets[:, :3, :3]).as_quat()  # x, y, z, w: TRAC-IK's order
    lo, hi = arm.sample_box()
    mid = (lo + hi) / 2
    out: dict[str, list] = {"ok": [], "t": [], "status_ok": []}
    for T, quat in zip(targets, quats, strict=True):
        t0 = time.perf_counter()
        r = pytracik.ik(solver, mid, *T[:3, 3], *quat)
        out["t"].append(time.perf_counter() - t0)
        out["status_ok"].append(r[0] >= 0)  # < 0: no solution within the timeout
        out["ok"].append(r[0] >= 0 and judge(arm, T, np.asarray(r[1:])))
    return out


def summary(run: dict[str, list], prefix: str) -> dict[str, float]:
    t = np.array(run["t"])
    ok = np.array(run["ok"])
    return {
        f"{prefix}_success": float(ok.mean()),
        f"{prefix}_median_ms": float(np.median(t)) * 1e3,
        f"{prefix}_p95_ms": float(np.percentile(t, 95)) * 1e3,
        f"{prefix}_median_ms_of_successes": float(np.median(t[ok])) * 1e3 if ok.any() else math.nan,
    }


@pytest.mark.parametrize("name", list(ARMS))
def test_against_tracik(benchmark, name):
    text, base, tip, source = description(name)
    arm = Arm.from_urdf(text, base_link=base, tip_link=tip)
    k = SMOKE_TARGETS if benchmark.disabled else TARGETS
    lo, hi = arm.sample_box()
    Q = lo + np.random.default_rng(16).random((k, arm.n)) * (hi - lo)
    targets = arm.fk(Q)
    ours: dict[str, list] = {"ok": [], "t": []}
    runs: dict[str, dict[str, list]] = {}

    def run():
        for i, T in enumerate(targets):
            t0 = time.perf_counter()
            res = solve_ik(arm, T, seed=20_000 + i)
            ours["t"].append(time.perf_counter() - t0)
            ours["ok"].append(res.success and judge(arm, T, res.q))
        for timeout in TRACIK_TIMEOUTS_S:
            runs[f"tracik_{timeout * 1e3:g}ms"] = tracik_run(arm, text, base, tip, targets, timeout)

    benchmark.pedantic(run, rounds=1, iterations=1)
    info: dict[str, object] = dict(source=source, targets=k, **summary(ours, "optframe"))
    for label, r in runs.items():
        info.update(summary(r, label), **{f"{label}_reported_failures": int(k - sum(r["status_ok"]))})
    default = f"tracik_{TRACIK_TIMEOUTS_S[0] * 1e3:g}ms"
    info["median_ratio"] = info["optframe_median_ms"] / info[f"{default}_median_ms"]
    benchmark.extra_info.update(info)
    shown = (f"{key}={v:.4g}" if isinstance(v, float) else f"{key}={v}" for key, v in info.items())
    print(f"\n{name}: " + ", ".join(shown))
    assert all(ours["ok"]), f"optframe solved {sum(ours['ok'])}/{k}"
