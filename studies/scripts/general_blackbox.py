"""A generalisation check of issue 12's default on the whole Hedar suite, used as a new user would:
each function a plain callable (no gradient, no smoothness flag, no target) with its box, handed
to ``optframe.minimize`` (the default ``auto``), to dual annealing and to CMA-ES BIPOP, each with
the whole budget. Success is the issue's held-out rule, ``f - f* <= 1e-6 max(1, |f*|)`` at the end.

The problems: the suite's fixed-size functions and its scalable ones at n = 2, 5 and 10 (Powell at
4, 8 and 12, its sizes being multiples of 4), 63 in all. Hedar's suite is a development suite
(nothing here is a held-out function); the point is that ``auto`` is not scored only where its
study files run it, with analytic gradients.

Run: ``python studies/scripts/general_blackbox.py [--budgets 2000 10000] [--seeds 5] [--workers 2]``;
prints the success rate per method and budget and every problem where ``auto`` solves fewer
seeds than a peer.
"""

from __future__ import annotations

import argparse
import collections
import itertools
import multiprocessing
from typing import Any

import numpy as np
from tqdm import tqdm

import optframe

METHODS = ("auto", "scipy:dual_annealing", "cma:bipop")
FIXED = (
    "beale",
    "bohachevsky1",
    "bohachevsky2",
    "bohachevsky3",
    "booth",
    "branin",
    "colville",
    "easom",
    "goldstein_price",
    "hartmann3",
    "hartmann6",
    "hump",
    "matyas",
    "power_sum",
    "shekel5",
    "shekel7",
    "shekel10",
    "shubert",
)
SCALABLE = (
    "ackley",
    "dixon_price",
    "griewank",
    "levy",
    "michalewicz",
    "perm",
    "perm0",
    "powell",
    "rastrigin",
    "rosenbrock",
    "schwefel",
    "sphere",
    "sum_squares",
    "trid",
    "zakharov",
)


def problem_specs() -> list[str]:
    """The 63 problems: fixed-size functions, and scalable ones at n = 2, 5, 10 (Powell 4, 8, 12)."""
    specs = [f"hedar:{name}" for name in FIXED]
    for name in SCALABLE:
        dims = (4, 8, 12) if name == "powell" else (2, 5, 10)
        specs += [f"hedar:{name}(n={n})" for n in dims]
    return specs


def run_one(task: tuple[str, str, int, int]) -> dict[str, Any]:
    """One run as a user would make it: the problem as a plain callable and its bounds."""
    spec, method, budget, seed = task
    problem = optframe.make_problem(spec)

    def f(x: np.ndarray) -> float:
        return float(problem.evaluate(np.asarray(x, dtype=float)[None, :])[0])

    bounds = list(zip(problem.lower.tolist(), problem.upper.tolist(), strict=True))
    result = optframe.minimize(f, bounds, method=method, seed=seed, max_evals=budget)
    solved = result.fun - problem.f_star <= 1e-6 * max(1.0, abs(problem.f_star))
    return {"spec": spec, "method": method, "budget": budget, "seed": seed, "solved": bool(solved)}


def report(records: list[dict[str, Any]], budgets: list[int], seeds: int) -> None:
    solved: dict[tuple[int, str, str], int] = collections.Counter()
    for r in records:
        solved[(r["budget"], r["spec"], r["method"])] += r["solved"]
    specs = problem_specs()
    for budget in budgets:
        total = {m: sum(solved[(budget, s, m)] for s in specs) for m in METHODS}
        runs = len(specs) * seeds
        print(
            f"budget {budget}: " + ", ".join(f"{m} {total[m]}/{runs} ({100 * total[m] / runs:.1f} %)" for m in METHODS)
        )
        for s in specs:
            best_peer = max(solved[(budget, s, m)] for m in METHODS[1:])
            if solved[(budget, s, "auto")] < best_peer:
                print(
                    f"  {s}: auto {solved[(budget, s, 'auto')]}/{seeds}, "
                    + ", ".join(f"{m} {solved[(budget, s, m)]}" for m in METHODS[1:])
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--budgets", type=int, nargs="+", default=[2000, 10000], help="evaluation budgets")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    budgets = args.budgets
    tasks = list(itertools.product(problem_specs(), METHODS, budgets, range(args.seeds)))
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        records = list(tqdm(pool.imap_unordered(run_one, tasks, chunksize=4), total=len(tasks), unit="run"))
    report(records, budgets, args.seeds)


if __name__ == "__main__":
    main()
