"""The cells of report tables: runs grouped into rows, filtered by a condition, aggregated per
column (the query language of :mod:`optframe.studies.query` applied to a DataFrame of runs).
Shared by the summary tables (:mod:`optframe.studies.tables`), the solutions tables
(:mod:`optframe.studies.solutions`) and the summary lines (:mod:`optframe.studies.summary`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .query import Column, Condition, Field, aggregate, condition_values, field_values, is_missing


def row_groups(runs: Any, rows: Sequence[Field]) -> list[tuple[tuple[Any, ...], Any]]:
    """Row groups in the order their first run appears (runs come in the study file's order)."""
    keys = [tuple(field_values(runs, f).tolist()) for f in rows]
    order: dict[tuple[Any, ...], list[int]] = {}
    for i, key in enumerate(zip(*keys, strict=True)):
        order.setdefault(tuple(None if is_missing(k) else k for k in key), []).append(i)
    return [(key, runs.iloc[idx]) for key, idx in order.items()]


def filtered_runs(runs: Any, where: Condition | None) -> Any:
    """The runs that satisfy ``where`` (all of them without a condition); a missing value fails it."""
    if where is None or runs.empty:
        return runs
    keep = condition_values(runs, where)
    return runs[[bool(v) if not is_missing(v) else False for v in keep]]


def cell(group: Any, c: Column) -> Any:
    """One column's aggregate over a group of runs (after the column's own ``where``)."""
    return aggregate(condition_values(filtered_runs(group, c.only), c.cond).tolist(), c.agg)


def cells(group: Any, columns: Sequence[Column]) -> dict[str, Any]:
    """Each column's aggregate over a group of runs, by column label."""
    return {c.label: cell(group, c) for c in columns}


__all__ = ["cell", "cells", "filtered_runs", "row_groups"]
