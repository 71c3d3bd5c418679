"""Issue 12's wall-time comparison, made fairly: the default ``auto``, pycma's CMA-ES BIPOP and
scipy's dual annealing interleaved in one process, serially, on BBOB f1-f24 at the given
dimensions, instance 1, one seed, each run stopping at f_opt + 1e-6 or the budget.

The stored times of ``studies/general_bbob_*.toml`` come from different sessions, loads and
worker counts, so they compare poorly; here each function is run by the three methods in turn,
so a change of load hits all three alike. Prints the median and total wall time per method.

Run: ``python studies/scripts/general_walltime.py [--budget 2000] [--dims 2 5 10] [--seed 1]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import optframe

METHODS = ("auto", "cma:bipop", "scipy:dual_annealing")


def wall_times(budget: int, dims: list[int], seed: int) -> dict[str, list[float]]:
    """Seconds per run, per method, over f1-f24 at each dimension (instance 1)."""
    times: dict[str, list[float]] = {m: [] for m in METHODS}
    for n in dims:
        for f in range(1, 25):
            problem = optframe.make_problem(f"bbob:f{f}(n={n}, instance=1)")
            stopping = optframe.Stopping(max_evals=budget, target=problem.f_star + 1e-6)
            for method in METHODS:
                algorithm = optframe.make_algorithm(method)
                t0 = time.perf_counter()
                algorithm.run(problem, seed=seed, stopping=stopping)
                times[method].append(time.perf_counter() - t0)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--budget", type=int, default=2000)
    parser.add_argument("--dims", type=int, nargs="+", default=[2, 5, 10], help="dimensions")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    dims = args.dims
    warm_up = optframe.make_problem("bbob:f1(n=2, instance=1)")
    for method in METHODS:  # imports and compiled kernels are not charged to the first function
        optframe.make_algorithm(method).run(warm_up, seed=0, stopping=optframe.Stopping(max_evals=100))
    times = wall_times(args.budget, dims, args.seed)
    print(f"budget {args.budget}, n = {dims}, {len(times['auto'])} runs per method")
    for method, ts in times.items():
        print(f"  {method:22s} median {statistics.median(ts):.3f} s per run, total {sum(ts):.1f} s")


if __name__ == "__main__":
    main()
