"""optframe's own CMA-ES (``cmaes``) against pycma's (``cma``): cost per evaluation and
evaluations to a target, measured in the same process.

Overhead: 10,000-evaluation runs of ``cmaes*`` and ``cma*`` (restarted at the default
population, lambda = 10 at n = 10, until the budget ends) on the 20 us 10-D function of
test_auto_overhead.py, against 10,000 bare calls of it; the runs are interleaved and the
minimum of a few rounds is kept (a shared machine). Reported: each one's time per evaluation as
a ratio to the bare call and ``cmaes``'s framework cost (time per evaluation minus the bare
call) as a fraction of pycma's. Asserted: ``cmaes`` costs at most half of pycma's overhead per
evaluation (measured: far less; see extra_info).

Evaluations to the target f_opt + 1e-8 on BBOB f1 (sphere), f2 (separable ellipsoid),
f8 (Rosenbrock), f10 (rotated ellipsoid) and f15 (rotated Rastrigin, with IPOP restarts,
``*(grow=2)``) at n = 10, instance 1, seeds 0-2; reported per function as ERT (evaluations
spent over all seeds / successes) for both, and asserted: ``cmaes``'s ERT at most twice pycma's
on the unimodal four (a regression guard for the update equations).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from test_auto_overhead import BUDGET, N, _problem, spin_rastrigin

import optframe

ROUNDS = 3
BBOB = {1: 60_000, 2: 60_000, 8: 60_000, 10: 60_000, 15: 200_000}
SEEDS = range(3)


def _per_eval(spec: str, budget: int = BUDGET, seed: int = 0) -> float:
    t0 = time.perf_counter()
    r = optframe.make_algorithm(spec).run(_problem(), seed=seed, stopping=optframe.Stopping(max_evals=budget))
    return (time.perf_counter() - t0) / r.nfev


def _bare(calls: int = BUDGET) -> float:
    x = np.full((1, N), 0.3)
    t0 = time.perf_counter()
    for _ in range(calls):
        spin_rastrigin(x)
    return (time.perf_counter() - t0) / calls


def _overhead() -> dict[str, float]:
    _per_eval("cmaes*", 2_000), _per_eval("cma*", 2_000)  # warm-up (imports, caches)
    bare = ours = theirs = np.inf
    for _ in range(ROUNDS):
        bare = min(bare, _bare())
        ours = min(ours, _per_eval("cmaes*"))
        theirs = min(theirs, _per_eval("cma*"))
    return {
        "bare_us": bare * 1e6,
        "cmaes_us": ours * 1e6,
        "cma_us": theirs * 1e6,
        "cmaes_ratio": ours / bare,
        "cma_ratio": theirs / bare,
        "overhead_fraction": (ours - bare) / (theirs - bare),
    }


def test_cmaes_overhead_per_evaluation(benchmark):
    pytest.importorskip("cma")
    if benchmark.disabled:
        benchmark(_per_eval, "cmaes*", 300)  # a smoke run
        return
    figures = benchmark.pedantic(_overhead, rounds=1, iterations=1)
    benchmark.extra_info.update(figures)
    print(
        "\nper evaluation: bare {bare_us:.1f} us, cmaes* {cmaes_us:.1f} us (ratio {cmaes_ratio:.2f}), "
        "cma* {cma_us:.1f} us (ratio {cma_ratio:.2f}); cmaes's framework cost {overhead_fraction:.2f} "
        "of pycma's".format(**figures)
    )
    assert figures["overhead_fraction"] <= 0.5


def _ert(spec: str, fid: int, budget: int) -> tuple[float, int]:
    problem = optframe.make_problem(f"bbob:f{fid}(n=10, instance=1)")
    target = problem.f_star + 1e-8
    spent, solved = 0, 0
    for seed in SEEDS:
        r = optframe.make_algorithm(spec).run(
            problem, seed=seed, stopping=optframe.Stopping(max_evals=budget, target=target)
        )
        spent += r.nfev
        solved += r.fun <= target
    return (spent / solved if solved else np.inf), solved


def _bbob() -> dict[str, float]:
    out: dict[str, float] = {}
    for fid, budget in BBOB.items():
        restart = "*(grow=2)" if fid == 15 else ""
        for label, spec in (("cmaes", "cmaes" + restart), ("cma", "cma" + restart)):
            ert, solved = _ert(spec, fid, budget)
            out[f"f{fid}_{label}_ert"], out[f"f{fid}_{label}_solved"] = ert, solved
    return out


def test_cmaes_evaluations_to_target_on_bbob(benchmark):
    pytest.importorskip("cma")
    pytest.importorskip("cocoex")
    if benchmark.disabled:
        benchmark(_ert, "cmaes", 1, 3_000)  # a smoke run
        return
    figures = benchmark.pedantic(_bbob, rounds=1, iterations=1)
    benchmark.extra_info.update(figures)
    print()
    for fid in BBOB:
        print(
            f"bbob f{fid} n=10: cmaes ERT {figures[f'f{fid}_cmaes_ert']:.0f} "
            f"({figures[f'f{fid}_cmaes_solved']}/{len(SEEDS)}), cma ERT {figures[f'f{fid}_cma_ert']:.0f} "
            f"({figures[f'f{fid}_cma_solved']}/{len(SEEDS)})"
        )
    for fid in (1, 2, 8, 10):
        assert figures[f"f{fid}_cmaes_ert"] <= 2 * figures[f"f{fid}_cma_ert"], fid
