"""A study's BBOB runs in COCO's data format, for ``cocopp`` (``optframe study report STORE --coco DIR``).

One folder per algorithm, ``DIR/<label>/``, laid out as COCO's own ``bbob`` logger writes it
(data format ``bbob-new2``, the one cocopp 2.x reads)::

    bbobexp_f<F>.info              one block per dimension: the header line, a comment, and
                                   the data file with "instance:evaluations|f - f_opt" per run
    data_f<F>/bbobexp_f<F>_DIM<D>.dat    per run: a "%" header, then the improvements that reach a
                                         new target level 10^(k/5) of f - f_opt (COCO's rule)
    data_f<F>/bbobexp_f<F>_DIM<D>.tdat   per run: the best value after 1, 2, ..., D evaluations
                                         and then D 10^(i/20) evaluations (COCO's checkpoints)

Each data line is ``evaluations 0 (best f - f_opt) best_f best_f``. The store's trace holds the
best value at every improvement of the evaluator's best point with the evaluator's count, so
every line is exact, not interpolated, and the last line of each run is its total count
``nfev``: no evaluation is logged that the evaluator did not count. x is not stored per
improvement, so the x columns are left out (cocopp does not read them).

A run is a BBOB run when its problem describes itself as ``suite = "bbob"`` (the ``bbob:``
family); other runs of the study are skipped. Failed runs are skipped (the report lists them).
Then ``python -m cocopp DIR/<label> [DIR/<other> ...]`` draws COCO's figures and tables, and
archived data of other algorithms can be added by name (``python -m cocopp DIR/em-mdfp
bbob/2009/BIPOP-CMA-ES``), which cocopp downloads from COCO's archive.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .store import KEY

PRECISION = 1e-8  # COCO's final target, written into every .info header
_HEADER = (
    "% f evaluations | g evaluations | best noise-free fitness - Fopt ({fopt:.12e}) + sum g_i+ | "
    "measured fitness | best measured fitness or single-digit g-values"
)


@cache
def bbob_triple(problem_spec: str) -> tuple[int, int, int] | None:
    """``(function, n, instance)`` of a run's problem when it is a BBOB problem, else None."""
    from optframe.registry import make_problem

    try:
        info = make_problem(problem_spec).describe()
    except Exception:  # not buildable here (a plugin missing): not a BBOB run we can write
        return None
    if info.get("suite") != "bbob":
        return None
    return int(info["function"]), int(info["n"]), int(info["instance"])


def folder_name(label: str) -> str:
    """A file-safe folder name for an algorithm label (``em>bfgs`` -> ``em_bfgs``)."""
    return re.sub(r"[^\w.\-]+", "_", label).strip("_") or "algorithm"


def write_coco(runs: pd.DataFrame, traces: pd.DataFrame, folder: str | Path) -> dict[str, Path]:
    """Write every algorithm's BBOB runs under ``folder``; returns label -> its folder.

    ``runs`` and ``traces`` are the store's tables (:func:`~optframe.studies.reports.load_runs`,
    :func:`~optframe.studies.reports.load_traces`).
    """
    folder = Path(folder)
    ok = runs[~runs["failed"]].copy() if len(runs) else runs
    if ok.empty:
        return {}
    triples = [bbob_triple(str(s)) for s in ok["problem_spec"]]
    ok["coco_triple"] = triples
    ok = ok[[t is not None for t in triples]]
    by_run = {k: g for k, g in traces.groupby(KEY, sort=False)}
    written: dict[str, Path] = {}
    names: dict[str, str] = {}
    for label, g in ok.groupby("algorithm", sort=False):
        name = folder_name(str(label))
        if name in names:
            name = f"{name}-{len(names)}"  # two labels that clean to one name
        names[name] = str(label)
        written[str(label)] = _write_algorithm(folder / name, str(label), g, by_run)
    return written


def write_coco_from(
    source: str | Path, folder: str | Path, *, study: str | None = None, store: str | Path | None = None
) -> dict[str, Path]:
    """:func:`write_coco` for the runs in a store or a study file's store (as ``study report`` takes
    them), and :func:`bbob_tables` in ``folder/bbob_tables.md``.
    """
    from .reports import load_runs, load_traces, resolve
    from .store import Store

    path, study = resolve(source, study, store)
    with Store(path, create=False) as db:
        runs, traces = load_runs(db, study), load_traces(db, study)
        order = [a for s in db.studies() if study is None or s["name"] == study for a in s["algorithms"]]
    if len(runs):  # the study file's order of algorithms, in the folders' listing and the tables
        rank = {a: i for i, a in reversed(list(enumerate(order)))}
        runs = runs.iloc[np.argsort([rank.get(a, len(rank)) for a in runs["algorithm"]], kind="stable")]
    written = write_coco(runs, traces, folder)
    if written:
        (Path(folder) / "bbob_tables.md").write_text(bbob_tables(runs, traces))
    return written


def bbob_tables(runs: pd.DataFrame, traces: pd.DataFrame, target: float = PRECISION) -> str:
    """COCO's summary of a BBOB study as markdown, pooled over instances and repetitions as COCO does.

    1. Per function group and dimension: the fraction of (function, instance, repetition) runs
       that reached ``f - f_opt <= target``, per algorithm.
    2. Per function and dimension: ERT at ``target`` in evaluations (COCO's definition: all
       evaluations of all runs, each counted until its first hit, over the number of hits),
       with the runs that hit, ``inf`` when none did; the best ERT of the row in bold.
    """
    from .metrics import ert, first_hits

    ok = runs[~runs["failed"]].copy()
    ok["coco_triple"] = [bbob_triple(str(s)) for s in ok["problem_spec"]]
    ok = ok[ok["coco_triple"].notna()]
    if ok.empty:
        return "No BBOB runs.\n"
    ok["function"] = [t[0] for t in ok["coco_triple"]]
    ok["dim"] = [t[1] for t in ok["coco_triple"]]
    hits = first_hits(ok, traces, [target])[target]
    ok["hit"] = hits.loc[pd.MultiIndex.from_frame(ok[KEY])].to_numpy()
    ok["group"] = [_group(f) for f in ok["function"]]
    algos = list(dict.fromkeys(ok["algorithm"]))
    out = [
        f"Target: f - f_opt <= {target:g}; {ok['problem'].nunique()} problems, {len(ok)} runs ({', '.join(algos)}).",
        "",
        "**Solved** (fraction of the group's runs that reached the target):",
        "",
        "| group | n | " + " | ".join(algos) + " |",
        "|---|---:|" + "---:|" * len(algos),
    ]
    by_group = sorted(ok.groupby(["group", "dim"]), key=lambda kv: (_GROUP_ORDER.index(kv[0][0]), kv[0][1]))
    for (group, dim), g in by_group:
        cells = [f"{g[g['algorithm'] == a]['hit'].notna().mean():.2f}" for a in algos]
        out.append(f"| {group} | {dim} | " + " | ".join(cells) + " |")
    out += [
        "",
        "**ERT** (evaluations; in brackets the runs that reached the target / all runs; best in bold):",
        "",
        "| f | n | " + " | ".join(algos) + " |",
        "|---|---:|" + "---:|" * len(algos),
    ]
    for (function, dim), g in ok.groupby(["function", "dim"], sort=True):
        values = {
            a: ert(g[g["algorithm"] == a]["hit"].to_numpy(float), g[g["algorithm"] == a]["nfev"].to_numpy(float))
            for a in algos
        }
        best = min(values.values())
        cells = []
        for a in algos:
            sub = g[g["algorithm"] == a]
            text = "inf" if math.isinf(values[a]) else f"{values[a]:.3g}"
            text = f"**{text}**" if values[a] == best and not math.isinf(best) else text
            cells.append(f"{text} ({int(sub['hit'].notna().sum())}/{len(sub)})")
        out.append(f"| f{function} | {dim} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


_GROUP_ORDER = ["separable", "moderate", "ill-conditioned", "multimodal", "weakly-structured", "other"]


def _group(function: int) -> str:
    from .study import SUITE_GROUPS

    return next((g for a, b, g in SUITE_GROUPS["bbob"] if a <= function <= b), "other")


def _write_algorithm(out: Path, label: str, runs: pd.DataFrame, by_run: dict[Any, pd.DataFrame]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    fd = runs.assign(
        coco_f=[t[0] for t in runs["coco_triple"]],
        coco_d=[t[1] for t in runs["coco_triple"]],
        coco_i=[t[2] for t in runs["coco_triple"]],
    )
    for function, fg in fd.groupby("coco_f", sort=True):
        blocks = []
        (out / f"data_f{function}").mkdir(exist_ok=True)
        for dim, dg in fg.groupby("coco_d", sort=True):
            rel = f"data_f{function}/bbobexp_f{function}_DIM{dim}"
            dg = dg.sort_values(["coco_i", "repetition"], kind="stable")
            dat, tdat, entries = [], [], []
            for row in dg.itertuples(index=False):
                key = tuple(getattr(row, k) for k in KEY)
                run_dat, run_tdat, final_gap = _run_lines(by_run.get(key), int(row.nfev), float(row.f_star), int(dim))
                dat.extend(run_dat)
                tdat.extend(run_tdat)
                entries.append(f"{row.coco_i}:{int(row.nfev)}|{final_gap:.1e}")
            (out / f"{rel}.dat").write_text("\n".join(dat) + "\n")
            (out / f"{rel}.tdat").write_text("\n".join(tdat) + "\n")
            blocks.append(_info_block(function, dim, label, rel, entries))
        (out / f"bbobexp_f{function}.info").write_text("\n".join(blocks) + "\n")
    return out


def _info_block(function: int, dim: int, label: str, rel: str, entries: Iterable[str]) -> str:
    alg = label.replace("'", "")
    head = (
        f"suite = 'bbob', funcId = {function}, DIM = {dim}, Precision = {PRECISION:.3e}, algId = '{alg}', "
        f"coco_version = 'optframe', logger = 'bbob', data_format = 'bbob-new2', settings = ''"
    )
    return (
        f"{head}\n% written by optframe from a study store (evaluations counted by optframe's evaluator)\n"
        f"{rel}.dat, {', '.join(entries)}"
    )


def _run_lines(trace: pd.DataFrame | None, nfev: int, f_star: float, dim: int) -> tuple[list[str], list[str], float]:
    """One run's .dat and .tdat lines and its final f - f_opt (see :func:`target_rows`, :func:`budget_rows`)."""
    head = _HEADER.format(fopt=f_star)
    if trace is None or trace.empty:
        return [head], [head], float("inf")
    evals = trace["nfev"].to_numpy(int)
    best = trace["best_f"].to_numpy(float)
    dat = [_line(int(evals[i]), best[i], f_star) for i in target_rows(best - f_star)]
    tdat = [_line(int(e), best[i], f_star) for e, i in budget_rows(evals, nfev, dim)]
    if evals[-1] < nfev:  # the run went on without improving: COCO's logger writes its last evaluation
        dat.append(_line(nfev, best[-1], f_star))
    if not tdat or int(tdat[-1].split()[0]) < nfev:
        tdat.append(_line(nfev, best[-1], f_star))
    return [head, *dat], [head, *tdat], float(best[-1] - f_star)


def target_rows(gaps: np.ndarray) -> list[int]:
    """The improvements COCO's ``.dat`` logs: the first one, then each that first reaches a new
    target level ``10^(k/5)`` of ``f - f_opt`` (the levels cocopp's targets are made of), and the
    last (the run's best). Counts and values are the trace's, unchanged.
    """
    with np.errstate(divide="ignore"):
        level = np.floor(5 * np.log10(np.maximum(gaps, 0.0)))  # -inf once f_opt itself is reached
    keep, lowest = [0], level[0]
    for i in range(1, len(gaps)):
        if level[i] < lowest:
            keep.append(i)
            lowest = level[i]
    if keep[-1] != len(gaps) - 1:
        keep.append(len(gaps) - 1)
    return keep


def budget_rows(evals: np.ndarray, nfev: int, dim: int) -> list[tuple[int, int]]:
    """COCO's ``.tdat`` checkpoints ``(evaluations, trace row)``: the best value after evaluation
    1, 2, ..., dim and then ``dim * 10^(i/20)``, up to the run's ``nfev``.
    """
    steps = np.unique(np.r_[np.arange(1, dim + 1), np.round(dim * 10 ** (np.arange(1, 200) / 20))].astype(int))
    steps = steps[steps <= nfev]
    rows = np.searchsorted(evals, steps, side="right") - 1  # the last improvement at or before each
    return [(int(e), int(r)) for e, r in zip(steps, rows, strict=True) if r >= 0]


def _line(evals: int, f: float, f_star: float) -> str:
    gap = f - f_star
    return f"{evals} 0 {gap:+.9e} {f:+.9e} {f:+.9e}"


def logged_evaluations(folder: str | Path) -> dict[tuple[int, int, int], list[int]]:
    """Read back the final evaluation count of every run in an algorithm folder's .info files:
    ``(function, dim, instance) -> [evaluations, ...]`` (for checks and tests).
    """
    out: dict[tuple[int, int, int], list[int]] = {}
    for info in sorted(Path(folder).glob("bbobexp_f*.info")):
        head: dict[str, str] = {}
        for line in info.read_text().splitlines():
            if line.startswith("suite"):
                head = dict(re.findall(r"(\w+) = '?([^,']*)'?", line))
            elif line.startswith("data_"):
                for entry in line.split(", ")[1:]:
                    instance, rest = entry.split(":")
                    key = (int(head["funcId"]), int(head["DIM"]), int(instance))
                    out.setdefault(key, []).append(int(rest.split("|")[0]))
    return out


def dat_final_counts(path: str | Path) -> list[int]:
    """The last evaluation count of each run in a .dat file (for checks and tests)."""
    counts: list[int] = []
    last: int | None = None
    for line in Path(path).read_text().splitlines():
        if line.startswith("%"):
            if last is not None:
                counts.append(last)
            last = None
        elif line.strip():
            last = int(line.split()[0])
    if last is not None:
        counts.append(last)
    return counts


__all__ = [
    "PRECISION",
    "bbob_tables",
    "bbob_triple",
    "dat_final_counts",
    "folder_name",
    "logged_evaluations",
    "write_coco",
    "write_coco_from",
]
