"""1000 random reachable PUMA 560 targets (issue 5): the default IK method's success rate and
solve times, and EM-MDFP's success rate on the paper's objective under the same judge.

Targets: joint values uniform in the Table 4 limits, ``numpy.random.default_rng(0)``; each
target is solved from scratch with no initial guess (solver seed ``10000 + i``, a stream
independent of the targets'). Success: position error <= 1e-6 m, orientation angle <= 1e-6
rad, inside the limits, checked on the returned configuration by an independent FK pass.

Run: ``python studies/scripts/ik_puma.py [--targets 1000] [--em-targets 1000] [--em-method em-mdfp-ik]
[--em-orientation paper|frame] [--profile]``. ``--em-targets 0`` skips the (slow, ~0.4 s per
target) EM-MDFP runs; ``--targets 0`` the default method.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import time

import numpy as np

from optframe.ik import IKProblem, get_robot, solve_ik


def targets(k: int) -> np.ndarray:
    arm = get_robot("puma560")
    Q = arm.lower + np.random.default_rng(0).random((k, 6)) * (arm.upper - arm.lower)
    return arm.fk(Q)


def default_method(T: np.ndarray) -> None:
    arm = get_robot("puma560")
    solve_ik(arm, T[0], seed=0)  # warm-up: the solver's arrays are allocated once per arm
    times, its, ok, starts = [], [], 0, []
    for i, Ti in enumerate(T):
        t0 = time.perf_counter()
        res = solve_ik(arm, Ti, seed=10_000 + i)
        times.append(time.perf_counter() - t0)
        err = IKProblem(arm, Ti).errors(res.q)  # independent check of the returned configuration
        ok += bool(res.success and err.ok())
        its.append(res.iterations)
        starts.append(res.starts)
    t = np.array(times) * 1e3
    print(
        f"default method ('auto'): {ok}/{len(T)} solved ({100 * ok / len(T):.1f} %) "
        "at 1e-6 m / 1e-6 rad inside the limits"
    )
    print(
        f"  time per target: median {np.median(t):.3f} ms, mean {t.mean():.3f} ms, "
        f"p90 {np.percentile(t, 90):.3f} ms, p99 {np.percentile(t, 99):.3f} ms, max {t.max():.3f} ms"
    )
    print(
        f"  iterations: median {statistics.median(its)}, mean {np.mean(its):.2f}, max {max(its)}; "
        f"starts: median {statistics.median(starts)}, max {max(starts)}"
    )


def em_runs(T: np.ndarray, method: str, orientation: str = "paper") -> None:
    arm = get_robot("puma560")
    ok, pos, rot, evals, t0 = 0, [], [], [], time.perf_counter()
    for i, Ti in enumerate(T):
        res = solve_ik(
            arm,
            Ti,
            method=method,
            orientation=orientation,
            position="squared",
            seed=20_000 + i,
            restarts=1,
            max_evals=100_000,
        )
        ok += res.success
        pos.append(res.position_error)
        rot.append(res.rotation_error)
        evals.append(res.evaluations)
    pos, rot = np.array(pos), np.array(rot)
    what = "the paper's objective (Eqs. 1-3" if orientation == "paper" else "the frame objective (sum |d_j - h_j|^2"
    print(
        f"{method} on {what}, squared position; one run per target): {ok}/{len(T)} "
        f"solved ({100 * ok / len(T):.1f} %) under the same judge; {time.perf_counter() - t0:.0f} s"
    )
    print(
        f"  position error: median {np.median(pos):.2e} m; angle: median {np.median(rot):.2e} rad, "
        f"90th pct {np.percentile(rot, 90):.2e} rad; within 1e-6 m alone: {np.mean(pos <= 1e-6) * 100:.1f} %, "
        f"within 1e-6 rad alone: {np.mean(rot <= 1e-6) * 100:.1f} %; evaluations median {statistics.median(evals)}"
    )


def profile(T: np.ndarray) -> None:
    arm = get_robot("puma560")
    pr = cProfile.Profile()
    pr.enable()
    for i, Ti in enumerate(T[:200]):
        solve_ik(arm, Ti, seed=10_000 + i)
    pr.disable()
    out = io.StringIO()
    pstats.Stats(pr, stream=out).sort_stats("tottime").print_stats(12)
    print(out.getvalue())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--em-targets", type=int, default=1000)
    ap.add_argument("--em-method", default="em-mdfp-ik", help="spec of the EM-MDFP runs (default em-mdfp-ik)")
    ap.add_argument(
        "--em-orientation",
        choices=["paper", "frame"],
        default="paper",
        help="orientation term for the EM runs (default the paper's Eq. 2)",
    )
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    T = targets(max(args.targets, args.em_targets))
    if args.targets:
        default_method(T[: args.targets])
    if args.profile:
        profile(T)
    if args.em_targets:
        em_runs(T[: args.em_targets], args.em_method, args.em_orientation)


if __name__ == "__main__":
    main()
