"""The paper's Table 5 (PUMA 560, Example 2, joint limits released) against the 8 solutions
found by ``solve_ik(..., all_solutions=True)``.

For every row of Table 5: the nearest solution found (max |wrapped joint difference|, deg),
the row's true errors against the exact target (FK of 15..65 deg) and its value of the paper's
e (Eqs. 1-3, squared position). Run: ``python studies/scripts/ik_table5.py [--seed N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from optframe.ik import IKProblem, get_robot, make_target, solve_ik
from optframe.ik.arm import wrap_angle
from optframe.ik.paper import PUMA_JOINTS_DEG, TABLE_5_DEG


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=20, help="timed repetitions of the all-solutions search")
    args = ap.parse_args()
    arm = get_robot("puma560")
    target = make_target(joints=np.radians(PUMA_JOINTS_DEG), arm=arm)
    res = solve_ik(arm, target, seed=args.seed, all_solutions=True, release_limits=True)
    times, counts = [], []
    for r in range(args.repeat):
        t0 = time.perf_counter()
        rr = solve_ik(arm, target, seed=1000 + r, all_solutions=True, release_limits=True)
        times.append(time.perf_counter() - t0)
        counts.append(len(rr.solutions))
    print(
        f"solutions found: {len(res.solutions)}; "
        f"worst position error {max(s.position_error for s in res.solutions):.2e} m, "
        f"worst angle {max(s.rotation_error for s in res.solutions):.2e} rad"
    )
    print(
        f"all-solutions time over {args.repeat} seeds: median {statistics.median(times) * 1e3:.2f} ms, "
        f"max {max(times) * 1e3:.2f} ms; solutions found per run: min {min(counts)}, max {max(counts)}"
    )
    ours = np.array([s.q for s in res.solutions])
    paper = IKProblem(arm, target)  # the paper's e: squared position + Eq. 2
    print(
        "\nrow | Table 5 (deg)                                         "
        "| nearest found (deg)                                   "
        "| max diff deg | pos err m | angle rad | paper e"
    )
    for i, row in enumerate(TABLE_5_DEG, start=1):
        q = np.radians(row)
        diff = np.degrees(np.abs(wrap_angle(ours - q))).max(axis=1)
        j = int(np.argmin(diff))
        err = paper.errors(q)
        print(
            f"{i:3d} | {' '.join(f'{v:9.4f}' for v in row)} | {' '.join(f'{v:9.4f}' for v in np.degrees(ours[j]))} "
            f"| {diff[j]:12.4f} | {err.position:.2e} | {err.rotation:.2e} | {paper.evaluate(q):.2e}"
        )


if __name__ == "__main__":
    main()
