"""Reproduce Tables 2 and 3 of Yin, Wang & Wei (2011) and print our numbers beside the paper's.

Table 2 (Booth):
  A. MDFP started from the paper's printed x(1) with the row's lambda: our number of steps to
     ||g|| < 1e-6 beside the paper's, and the range of counts over points that round to x(1).
  B. Full EM-MDFP runs, em(m=10, max_iter=30)>mdfp(step=lambda), for lambda = 0.1, ..., 1.0.
Table 3: the paper's protocol (m = 10; 30 EM iterations, 100 for Trid(6) and Michalewicz(5);
  MDFP lambda ~ U(0, 1) drawn once per run, 0.05 for Michalewicz(2), 0.008 for Michalewicz(5);
  epsilon = 1e-6) over ``--seeds`` seeds (default 30; the paper ran 10), with the MDFP
  safeguards on (the default) and with ``faithful=True``; em>bfgs beside it.

Usage::

    /work/venv/bin/python studies/paper_tables_2_3.py [--seeds 30] [--tables 2,3] [--json out.json]

The paper's Table 3 numbers are read from ``/work/shared/data/hedar_suite.json`` when it is
there (``paper_table3``), else from the copy below; Table 2 is transcribed from the paper.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

import optframe

SHARED_FACTS = Path("/work/shared/data/hedar_suite.json")

#: Table 2: (x(1), f(x(1)), MDFP steps, lambda), transcribed from the paper.
TABLE2 = [
    ((1.3843, 2.5867), 0.3219, 130, 0.1), ((1.2745, 2.8634), 0.1701, 70, 0.2),
    ((1.2524, 2.7525), 0.1251, 42, 0.3), ((1.0923, 2.9118), 0.0164, 28, 0.4),
    ((1.1791, 2.8806), 0.0606, 24, 0.5), ((1.1484, 2.7962), 0.0758, 18, 0.6),
    ((0.9709, 3.1807), 0.1254, 15, 0.7), ((0.6474, 3.4850), 0.4297, 12, 0.8),
    ((1.4567, 2.6599), 0.3786, 9, 0.9), ((1.1880, 2.9396), 0.1042, 5, 1.0),
]

#: Table 3 rows: (label, problem spec, EM iterations, MDFP lambda or None for random).
TABLE3 = [
    ("Beale", "hedar:beale", 30, None), ("Hump", "hedar:hump", 30, None),
    ("Matyas", "hedar:matyas", 30, None), ("Sum squares (5)", "hedar:sum_squares(n=5)", 30, None),
    ("Zakharov (2)", "hedar:zakharov(n=2)", 30, None), ("Levy (2)", "hedar:levy(n=2)", 30, None),
    ("Trid (6)", "hedar:trid(n=6)", 100, None), ("Michalewicz (2)", "hedar:michalewicz(n=2)", 30, 0.05),
    ("Michalewicz (5)", "hedar:michalewicz(n=5)", 100, 0.008),
]

#: The paper's Table 3 (best EM f, avg EM f, avg MDFP f, avg steps), used when the shared file is absent.
PAPER_TABLE3 = {
    "Beale": (0.0121, 0.0650, 0.0, 52), "Hump": (0.0, 0.0403, 0.0, 34), "Matyas": (0.0150, 0.1917, 0.0, 60),
    "Sum squares (5)": (0.3935, 1.3336, 0.0, 23), "Zakharov (2)": (0.0030, 0.0686, 0.0, 26),
    "Levy (2)": (0.0004, 0.1783, 0.0, 22), "Trid (6)": (-47.2770, -43.7232, -50.00, 28),
    "Michalewicz (2)": (-1.8003, -1.7571, -1.8013, 289), "Michalewicz (5)": (-4.2910, -3.7141, -4.6863, 2776),
}


def paper_table3() -> dict[str, tuple[float, float, float, float]]:
    """The paper's Table 3 from the shared facts file (same numbers as PAPER_TABLE3)."""
    if not SHARED_FACTS.exists():
        return PAPER_TABLE3
    entries = json.loads(SHARED_FACTS.read_text())["paper_table3"]["entries"]
    out = {}
    for label, spec, _, _ in TABLE3:
        n = optframe.make_problem(spec).n
        for e in entries:
            if e["id"] == spec.split(":")[1].split("(")[0] and e["n"] == n:
                out[label] = (e["em_best_f"], e["em_avg_f"], e["mdfp_avg_f"], e["mdfp_avg_steps"])
    return out if len(out) == len(TABLE3) else PAPER_TABLE3


# --------------------------------------------------------------------- Table 2
def table2_from_printed_points() -> list[dict[str, Any]]:
    booth = optframe.make_problem("hedar:booth")
    rows = []
    for x1, _, steps, lam in TABLE2:
        run = optframe.make_algorithm(f"mdfp(step={lam})").run(booth, x0=x1)
        faithful = optframe.make_algorithm(f"mdfp(step={lam}, faithful=True)").run(booth, x0=x1)
        rng = np.random.default_rng(int(lam * 10))
        counts = [optframe.make_algorithm(f"mdfp(step={lam})").run(booth, x0=x).nit
                  for x in np.asarray(x1) + rng.uniform(-5e-5, 5e-5, (200, 2))]
        rows.append({"lambda": lam, "x1": x1, "paper_steps": steps, "steps": run.nit, "faithful_steps": faithful.nit,
                     "rounded_min": min(counts), "rounded_max": max(counts), "f": run.fun,
                     "f_x1": float(booth.evaluate(np.asarray(x1)))})
    return rows


def table2_full_runs(seeds: int) -> list[dict[str, Any]]:
    booth = optframe.make_problem("hedar:booth")
    rows = []
    for x1, f1, steps, lam in TABLE2:
        chain = optframe.make_algorithm(f"em(m=10, max_iter=30)>mdfp(step={lam})")
        runs = [chain.run(booth, seed=s) for s in range(seeds)]
        rows.append({
            "lambda": lam, "paper_em_f": f1, "paper_steps": steps,
            "em_f_mean": float(np.mean([r.stages[0].fun for r in runs])),
            "steps_mean": float(np.mean([r.stages[1].nit for r in runs])),
            "steps_min": min(r.stages[1].nit for r in runs), "steps_max": max(r.stages[1].nit for r in runs),
            "f_max": max(r.fun for r in runs), "below_1e-10": sum(r.fun < 1e-10 for r in runs), "runs": seeds,
            "time_s": float(np.mean([r.time for r in runs])),
        })
    return rows


# --------------------------------------------------------------------- Table 3
def table3(seeds: int, faithful: bool) -> list[dict[str, Any]]:
    rows = []
    for label, spec, iterations, lam in TABLE3:
        problem = optframe.make_problem(spec)
        options = [f"step={lam}"] if lam is not None else []
        if faithful:
            options.append("faithful=True")
        mdfp = "mdfp" + (f"({', '.join(options)})" if options else "")
        chain = optframe.make_algorithm(f"em(m=10, max_iter={iterations})>{mdfp}")
        bfgs = optframe.make_algorithm(f"em(m=10, max_iter={iterations})>bfgs")
        t0 = time.perf_counter()
        runs = [chain.run(problem, seed=s) for s in range(seeds)]
        elapsed = time.perf_counter() - t0
        em_f = np.array([r.stages[0].fun for r in runs])
        steps = np.array([r.stages[1].nit for r in runs])
        reasons: dict[str, int] = {}
        for r in runs:
            reasons[r.stages[1].stop_reason] = reasons.get(r.stages[1].stop_reason, 0) + 1
        rows.append({
            "function": label, "spec": spec, "f_star": problem.f_star, "em_iterations": iterations,
            "lambda": "random" if lam is None else lam, "runs": seeds,
            "em_best_f": float(em_f.min()), "em_avg_f": float(em_f.mean()),
            "em_avg_f_se": float(em_f.std(ddof=1) / math.sqrt(seeds)),
            "final_avg_f": float(np.mean([r.fun for r in runs])),
            "steps_mean": float(steps.mean()), "steps_median": float(np.median(steps)),
            "success": sum(r.success for r in runs), "mdfp_stop_reasons": reasons,
            "em_bfgs_success": sum(bfgs.run(problem, seed=s).success for s in range(seeds)),
            "time_per_run_s": elapsed / seeds,
        })
    return rows


# --------------------------------------------------------------------- printing
def print_table2(printed: list[dict[str, Any]], full: list[dict[str, Any]]) -> None:
    print("Table 2 (Booth), A: MDFP from the paper's printed x(1), epsilon = 1e-6")
    print(f"{'lambda':>6} {'x(1)':>18} {'f(x(1))':>8} | {'paper steps':>11} {'ours':>5} {'faithful':>8} "
          f"{'x(1) +- 5e-5':>13} {'final f':>9}")
    for r in printed:
        lo, hi = r["rounded_min"], r["rounded_max"]
        rounded = f"{lo}..{hi}" if lo != hi else f"{lo}"
        print(f"{r['lambda']:6.1f} {str(r['x1']):>18} {r['f_x1']:8.4f} | {r['paper_steps']:11d} {r['steps']:5d} "
              f"{r['faithful_steps']:8d} {rounded:>13} {r['f']:9.1e}")
    print()
    print(f"Table 2 (Booth), B: full em(m=10, max_iter=30)>mdfp(step=lambda) runs, {full[0]['runs']} seeds per lambda")
    print(f"{'lambda':>6} | {'paper EM f':>10} {'ours (mean)':>11} | {'paper steps':>11} {'ours mean':>9} "
          f"{'min..max':>9} | {'max final f':>11} {'f < 1e-10':>9} {'time/run':>9}")
    for r in full:
        print(f"{r['lambda']:6.1f} | {r['paper_em_f']:10.4f} {r['em_f_mean']:11.4f} | {r['paper_steps']:11d} "
              f"{r['steps_mean']:9.1f} {str(r['steps_min']) + '..' + str(r['steps_max']):>9} | {r['f_max']:11.1e} "
              f"{str(r['below_1e-10']) + '/' + str(r['runs']):>9} {r['time_s'] * 1e3:7.2f}ms")
    print()


def print_table3(rows: list[dict[str, Any]], paper: dict[str, tuple], title: str) -> None:
    print(title)
    print(f"{'function':<16} {'lambda':>6} | {'EM best':>9} {'(paper)':>9} | {'EM avg':>9} {'(+-se)':>7} "
          f"{'(paper)':>9} | "
          f"{'final avg':>10} {'(paper)':>9} | {'steps mean':>10} {'median':>7} {'(paper)':>7} | {'success':>7} "
          f"{'em>bfgs':>7} | MDFP stop reasons")
    for r in rows:
        p = paper[r["function"]]
        lam = r["lambda"] if isinstance(r["lambda"], str) else f"{r['lambda']:g}"
        print(f"{r['function']:<16} {lam:>6} | {r['em_best_f']:9.4f} {p[0]:9.4f} | {r['em_avg_f']:9.4f} "
              f"{r['em_avg_f_se']:7.4f} {p[1]:9.4f} | {r['final_avg_f']:10.4f} {p[2]:9.4f} | {r['steps_mean']:10.1f} "
              f"{r['steps_median']:7.1f} {p[3]:7d} | {r['success']:3d}/{r['runs']:<3d} "
              f"{r['em_bfgs_success']:3d}/{r['runs']:<3d} | "
              f"{r['mdfp_stop_reasons']}")
    print()


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30, help="runs per row (the paper: 10)")
    parser.add_argument("--tables", default="2,3", help="which tables: 2, 3 or 2,3")
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    tables = {t.strip() for t in args.tables.split(",")}
    out: dict[str, Any] = {"seeds": args.seeds}
    if "2" in tables:
        out["table2_printed"] = table2_from_printed_points()
        out["table2_full"] = table2_full_runs(args.seeds)
        print_table2(out["table2_printed"], out["table2_full"])
    if "3" in tables:
        paper = paper_table3()
        out["table3"] = table3(args.seeds, faithful=False)
        print_table3(out["table3"], paper, f"Table 3, EM-MDFP with the MDFP safeguards (default), {args.seeds} seeds; "
                                           "success = |f - f*| <= 1e-6")
        out["table3_faithful"] = table3(args.seeds, faithful=True)
        print_table3(out["table3_faithful"], paper, f"Table 3, EM-MDFP with mdfp(faithful=True), {args.seeds} seeds")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=str))
    return out


if __name__ == "__main__":
    main()
