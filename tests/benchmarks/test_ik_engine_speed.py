"""Benchmarks of the compiled IK engine (issue 13) against rtb ``ik_LM`` (C++) in the same process.

Acceptance (issue 13): on random reachable targets (joint values uniform in the limits; judged
by the project's numpy FK at 1e-6 m / 1e-6 rad, inside the limits)

* one pose: median ``solve_ik`` time at most 0.5x rtb's on PUMA 560, UR5, Stanford, iiwa14
  and Panda at 100 % success, p95 at most rtb's p95 (``test_one_pose_against_rtb``);
* 10,000 PUMA targets in one call: at least 5e4 poses/s at 100 % (``test_many_targets``);
* all solutions of the Table 5 pose and 50 random PUMA poses: median at most 3 ms (limits on)
  and 1 ms (released), every solution found (``test_all_solutions``);
* unreachable targets: failure in at most 5 ms median, never a success (``test_unreachable``);
* the first call in a fresh process (warm cache) under 0.5 s (``test_first_call``).

The figures go to ``benchmark.extra_info`` and are printed; the ratio asserts are made only
with the benchmarks enabled (``--benchmark-only``), since the machine may be loaded. Under
``--benchmark-disable`` (CI's smoke run) a few targets run once and only correctness is asserted.
rtb is a benchmark-only peer (the ``[bench]`` extra); without it the rtb comparisons skip.
Run: ``python -m pytest tests/benchmarks/test_ik_engine_speed.py --benchmark-only -s``.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

import numpy as np
import pytest

from optframe.ik import get_robot, make_target, solve_ik, solve_ik_batch
from optframe.ik.paper import PUMA_JOINTS_DEG

sys.path.insert(0, os.path.dirname(__file__))
from rtb_peer import RTB_OPTIONS, rtb_robot  # noqa: E402

ARMS = ["puma560", "ur5", "stanford", "iiwa14", "panda"]
TARGETS, SMOKE = 1000, 5


def reachable(arm, k: int, seed: int = 0) -> np.ndarray:
    Q = arm.lower + np.random.default_rng(seed).random((k, arm.n)) * (arm.upper - arm.lower)
    return arm.fk(Q)


def judged(arm, T, q) -> bool:
    if q is None or not arm.within_limits(q):
        return False
    F = arm.fk(q)
    c = np.clip((np.trace(T[:3, :3].T @ F[:3, :3]) - 1) / 2, -1, 1)
    return bool(np.linalg.norm(F[:3, 3] - T[:3, 3]) <= 1e-6 and np.arccos(c) <= 1e-6 + 1e-8)


def report(benchmark, **figures) -> None:
    benchmark.extra_info.update(figures)
    print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in figures.items()))


@pytest.mark.parametrize("name", ARMS)
def test_one_pose_against_rtb(benchmark, name):
    pytest.importorskip("roboticstoolbox", reason="rtb is a benchmark peer: pip install 'optframe[bench]'")
    arm = get_robot(name)
    ets = rtb_robot(arm)
    T = reachable(arm, SMOKE if benchmark.disabled else TARGETS, seed=1)
    ours, theirs, ok, rtb_ok = [], [], 0, 0
    solve_ik(arm, T[0], seed=0)  # the kernels load from the cache once

    def run():
        nonlocal ok, rtb_ok
        for i, Ti in enumerate(T):  # interleaved, so both see the same load
            t0 = time.perf_counter()
            r = solve_ik(arm, Ti, seed=i)
            t1 = time.perf_counter()
            s = ets.ik_LM(Ti, **RTB_OPTIONS)
            t2 = time.perf_counter()
            ours.append(t1 - t0)
            theirs.append(t2 - t1)
            ok += r.success and judged(arm, Ti, r.q)
            rtb_ok += bool(s.success) and judged(arm, Ti, s.q)

    benchmark.pedantic(run, rounds=1, iterations=1)
    med, rmed = statistics.median(ours), statistics.median(theirs)
    p95, rp95 = float(np.percentile(ours, 95)), float(np.percentile(theirs, 95))
    report(
        benchmark,
        arm=name,
        targets=len(T),
        success=ok / len(T),
        rtb_success=rtb_ok / len(T),
        median_ms=med * 1e3,
        rtb_median_ms=rmed * 1e3,
        ratio=med / rmed,
        p95_ms=p95 * 1e3,
        rtb_p95_ms=rp95 * 1e3,
    )
    assert ok == len(T)
    if not benchmark.disabled:
        assert med <= 0.5 * rmed, f"median {med * 1e3:.3f} ms is {med / rmed:.2f}x rtb's"
        assert p95 <= rp95, f"p95 {p95 * 1e3:.3f} ms against rtb's {rp95 * 1e3:.3f} ms"


def test_many_targets(benchmark):
    arm = get_robot("puma560")
    T = reachable(arm, 200 if benchmark.disabled else 10_000, seed=2)
    solve_ik_batch(arm, T[:2], seed=0)
    res = benchmark.pedantic(lambda: solve_ik_batch(arm, T, seed=3), rounds=1, iterations=1)
    rate = len(T) / res.time
    report(benchmark, targets=len(T), poses_per_s=rate, success=float(res.success.mean()))
    assert res.success.all()
    if not benchmark.disabled:
        assert rate >= 5e4, f"{rate:.3g} poses/s"


def _all_solution_poses(k: int) -> list[np.ndarray]:
    arm = get_robot("puma560")
    return [arm.fk(np.radians(PUMA_JOINTS_DEG))] + list(reachable(arm, k, seed=4))


def reference_solutions(arm, T, i: int, released: bool) -> list[np.ndarray]:
    try:
        res = [solve_ik(arm, T, method="analytic", release_limits=released)]
    except ImportError:
        res = [solve_ik(arm, T, seed=1000 * k + i, all_solutions=True, release_limits=True) for k in (1, 2, 3)]
    found: list[np.ndarray] = []
    for r in res:
        for s in r.solutions:
            if (released or s.within_arm_limits) and not any(
                np.abs(np.mod(s.q - o + np.pi, 2 * np.pi) - np.pi).max() < 1e-6 for o in found
            ):
                found.append(s.q)
    return found


@pytest.mark.parametrize("released", [False, True], ids=["limits", "released"])
def test_all_solutions(benchmark, released):
    arm = get_robot("puma560")
    poses = _all_solution_poses(3 if benchmark.disabled else 50)
    times, counts = [], []
    solve_ik(arm, poses[0], seed=0, all_solutions=True, release_limits=released)  # kernels loaded once

    def run():
        for i, T in enumerate(poses):
            t0 = time.perf_counter()
            r = solve_ik(arm, T, seed=i, all_solutions=True, release_limits=released)
            times.append(time.perf_counter() - t0)
            counts.append(r)

    benchmark.pedantic(run, rounds=1, iterations=1)
    # Every solution: the closed form's (EAIK, each re-checked by FK) when it is installed, else
    # the union of three released searches with other seeds; with limits, those inside them.
    for i, (T, r) in enumerate(zip(poses, counts, strict=True)):
        ref = reference_solutions(arm, T, i, released)
        assert len(r.solutions) == len(ref), (i, r.message, len(ref))
        for s in r.solutions:
            assert any(np.abs(np.mod(s.q - o + np.pi, 2 * np.pi) - np.pi).max() < 1e-4 for o in ref)
        assert all(s.position_error <= 1e-9 and s.rotation_error <= 1e-9 for s in r.solutions)
    med = statistics.median(times)
    report(benchmark, released=released, poses=len(poses), median_ms=med * 1e3, max_ms=max(times) * 1e3)
    if not benchmark.disabled:
        assert med <= (1e-3 if released else 3e-3), f"median {med * 1e3:.2f} ms"


def test_unreachable(benchmark):
    arm = get_robot("puma560")
    points = [[2.0, 0.0, 0.0], [0.0, 1.5, 0.5], [0.3, 0.2, -1.8], [1.0, 1.0, 1.0], [0.0, 0.0, 3.0]]
    targets = [make_target(position=p).T for p in points]
    targets += [
        make_target(position=[r * np.cos(a), r * np.sin(a), 0.3]).T
        for r, a in zip(np.linspace(1.2, 2.5, 15), np.linspace(0, 6, 15), strict=True)
    ]
    times, results = [], []
    rtb_times = []
    solve_ik(arm, targets[0], seed=0)  # kernels loaded once
    try:
        ets = rtb_robot(arm)
    except ImportError:
        ets = None

    def run():
        for i, T in enumerate(targets):
            t0 = time.perf_counter()
            results.append(solve_ik(arm, T, seed=i))
            times.append(time.perf_counter() - t0)
            if ets is not None:
                t0 = time.perf_counter()
                ets.ik_LM(T, **RTB_OPTIONS)
                rtb_times.append(time.perf_counter() - t0)

    benchmark.pedantic(run, rounds=1, iterations=1)
    assert not any(r.success for r in results)
    assert all(r.q is not None and np.isfinite(r.position_error) for r in results)  # the closest pose
    med = statistics.median(times)
    figures = dict(targets=len(targets), median_ms=med * 1e3, max_ms=max(times) * 1e3)
    if rtb_times:
        figures.update(rtb_median_ms=statistics.median(rtb_times) * 1e3, ratio=med / statistics.median(rtb_times))
    report(benchmark, **figures)
    if not benchmark.disabled:
        assert med <= 5e-3, f"median {med * 1e3:.2f} ms"


FIRST_CALL = """
import time
t0 = time.perf_counter()
from optframe.ik import get_robot, solve_ik
arm = get_robot("puma560")
t1 = time.perf_counter()
r = solve_ik(arm, arm.fk([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), seed=0)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, r.success)
"""


def test_first_call(benchmark):
    """The first solve in a fresh process, with the kernel cache warm (filled by this run)."""
    solve_ik("puma560", get_robot("puma560").fk(np.zeros(6)), seed=0)  # fills the cache if it was cold
    out = benchmark.pedantic(
        lambda: subprocess.run(
            [sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, check=True
        ).stdout.split(),
        rounds=1,
        iterations=1,
    )
    imports, first, success = float(out[0]), float(out[1]), out[2] == "True"
    report(benchmark, import_s=imports, first_call_s=first)
    assert success
    if not benchmark.disabled:
        assert first < 0.5, f"first call {first:.3f} s"
