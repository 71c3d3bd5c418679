"""The statistics of a study's runs: first hits of targets (from the traces), COCO's ERT, and
the summary table (one row per study, problem and algorithm; the columns are described in
:mod:`optframe.studies.reports`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from .store import KEY

GROUP = ["study", "problem", "algorithm"]


def first_hits(runs: pd.DataFrame, traces: pd.DataFrame, targets: Sequence[float]) -> pd.DataFrame:
    """Per run (indexed by its key), the evaluations at which ``|best f - f*| <= t`` first held (NaN: never)."""
    index = pd.MultiIndex.from_frame(runs[KEY]) if len(runs) else pd.MultiIndex.from_tuples([], names=KEY)
    out = pd.DataFrame(index=index)
    if traces.empty:
        for t in targets:
            out[t] = np.nan
        return out
    tr = traces.merge(runs[[*KEY, "f_star"]], on=KEY, how="inner")
    gap = (tr["best_f"] - tr["f_star"]).abs()
    for t in targets:
        hit = tr.loc[gap <= t].groupby(KEY)["nfev"].min()
        out[t] = hit.reindex(index).astype(float).to_numpy()
    return out


def ert(evals_to_hit: np.ndarray, nfev: np.ndarray) -> float:
    """COCO's ERT: each run's evaluations until its first hit (NaN: no hit, then all of its
    evaluations count), summed over runs, divided by the number of hits.
    """
    hit = ~np.isnan(evals_to_hit)
    if not hit.any():
        return math.inf
    return float(np.where(hit, evals_to_hit, nfev).sum() / hit.sum())


def summary_table(
    runs: pd.DataFrame,
    traces: pd.DataFrame,
    targets: Sequence[float],
    order: dict[str, tuple[list[str], list[str]]] | None = None,
) -> pd.DataFrame:
    """One row per (study, problem, algorithm); columns described in the module docstring."""
    hits = first_hits(runs, traces, targets)
    rows = []
    for key, group in runs.groupby(GROUP, sort=False):
        rows.append({**dict(zip(GROUP, key, strict=True)), **_row(group, hits, targets)})
    table = pd.DataFrame(rows, columns=[*GROUP, *_columns(targets)])
    if order:
        table = in_study_order(table, order)
    return table.set_index(GROUP)


def _columns(targets: Sequence[float]) -> list[str]:
    return [
        "runs",
        "failed",
        "success",
        *[f"succ {t:g}" for t in targets],
        *[f"ERT {t:g}" for t in targets],
        "f best",
        "f mean",
        "f median",
        "f std",
        "nfev",
        "njev",
        "time",
    ]


def _row(group: pd.DataFrame, hits: pd.DataFrame, targets: Sequence[float]) -> dict[str, Any]:
    ok = group[~group["failed"]]
    fun, nfev = ok["fun"].to_numpy(float), ok["nfev"].to_numpy(float)
    known = ok["f_star"].notna().all() and len(ok) > 0
    row: dict[str, Any] = {
        "runs": len(group),
        "failed": int(group["failed"].sum()),
        "success": ok["success"].astype(float).mean() if len(ok) else np.nan,
    }
    run_hits = hits.loc[pd.MultiIndex.from_frame(ok[KEY])] if len(ok) else hits.iloc[:0]
    for t in targets:
        if not known:
            row[f"succ {t:g}"] = row[f"ERT {t:g}"] = np.nan
            continue
        reached = np.abs(fun - ok["f_star"].to_numpy(float)) <= t
        h = run_hits[t].to_numpy(float)
        h = np.where(reached & np.isnan(h), nfev, h)  # reached but no trace row: count all evaluations
        row[f"succ {t:g}"] = float(reached.mean())
        row[f"ERT {t:g}"] = ert(np.where(reached, h, np.nan), nfev)
    stats: dict[str, Callable[[Any], Any]] = {
        "f best": np.min,
        "f mean": np.mean,
        "f median": np.median,
        "f std": lambda v: np.std(v, ddof=1),
    }
    for name, fn in stats.items():
        row[name] = float(fn(fun)) if len(fun) > (name == "f std") else np.nan
    for name in ("nfev", "njev", "time"):
        row[name] = float(ok[name].astype(float).mean()) if len(ok) else np.nan
    return row


def in_study_order(table: pd.DataFrame, order: dict[str, tuple[list[str], list[str]]]) -> pd.DataFrame:
    """Rows in the study file's order (problems, then algorithms), not alphabetically."""
    if table.empty:
        return table
    rank = {
        (study, kind, label): i
        for study, (algos, probs) in order.items()
        for kind, labels in (("a", algos), ("p", probs))
        for i, label in enumerate(labels)
    }
    p = [rank.get((s, "p", x), len(rank)) for s, x in zip(table["study"], table["problem"], strict=True)]
    a = [rank.get((s, "a", x), len(rank)) for s, x in zip(table["study"], table["algorithm"], strict=True)]
    table = table.assign(_p=p, _a=a).sort_values(["study", "_p", "_a"], kind="stable")
    return table.drop(columns=["_p", "_a"]).reset_index(drop=True)
