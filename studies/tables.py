"""Report tables declared in a study file: ``[report]`` with custom tables built from run fields.

A study file may say which tables ``optframe study run`` prints when it is done, and define its
own tables from what every run stores::

    [report]
    print = ["table2", "targets"]        # custom tables by name, or the built-in "results",
                                         # "targets"; default: every custom table
    [[report.tables]]
    name = "table2"
    title = "Table 2: Booth"
    rows = ["tags.lambda"]               # one row per distinct value (default: problem, algorithm)
    across = "algorithm"                 # optional: each column once per distinct value of a field
    where = "tags.part == em-mdfp"       # optional: only the runs that satisfy it
    floatfmt = ".4g"                     # number format of the cells
    [report.tables.columns]              # column label = aggregation(field [op value])
    "EM f (mean)" = "mean(stages[0].fun)"
    "steps (median)" = "median(stages[-1].nit)"
    "solved" = "frac(gap <= 1e-6)"       # "k/n": runs that satisfy the comparison
    "paper steps" = "first(tags.paper_steps)"

Fields of a run
    ``fun``, ``gap`` (``|fun - f*|``), ``nfev``, ``njev``, ``nit``, ``time``, ``wall_time``,
    ``success`` (the problem's judge), ``stop_reason``, ``failed``, ``error_type``, ``problem``,
    ``algorithm``, ``study``, ``repetition``, ``n``, ``f_star``, ``algorithm_spec``,
    ``problem_spec``, ``tolerance`` (the run's ``tolerance`` tag, else its
    ``stopping.target_gap``) and ``within_tolerance`` (``gap <= tolerance``);
    ``stages[i].fun|nfev|njev|nit|time|stop_reason|success|spec`` (stage ``i`` of the chain,
    negative from the end); ``extra.<key>`` (the problem's ``run_metrics``), ``tags.<key>``,
    ``stopping.<key>``.
Aggregations
    ``count`` (values present), ``mean``, ``median``, ``min``, ``max``, ``std``, ``sum``,
    ``rate`` (fraction of true values), ``frac`` (``"k/n"``), ``first`` (the first value, for
    constants such as a tag), ``counts`` (each distinct value with its count: ``"gtol 7, max_iter 3"``).
    A comparison ``field <= value`` (``<``, ``<=``, ``>``, ``>=``, ``==``, ``!=``) turns the field
    into true/false first (the value may be another field of the same run, written as a stage
    attribute or a dotted name: ``nit == tags.paper_steps``); ``mean(time where success)``
    aggregates over the runs that satisfy the condition after ``where``. Missing values (a failed
    run, a stage a chain does not have) are skipped.

``kind = "solutions"``: the distinct final points ``x`` of the runs (after ``where``), per row
group. Points within ``tolerance`` (max absolute coordinate difference, in the displayed units)
are one solution; ``degrees = true`` shows radians as degrees and compares them modulo 360
(``period`` sets another period). The columns aggregate over the runs of each solution.
``reference = [[...], ...]`` lists known points (in the displayed units, e.g. a paper's table):
each is matched to its nearest solution (``match``: the largest difference called a match), and
is itself evaluated by the problem, so the same columns show its own errors.

The parser here needs no pandas (study files are validated before anything runs); the tables are
computed by :func:`build_table` from a report's runs. ``summary = [...]`` in ``[report]`` adds
closing lines with figures computed from the runs (:mod:`optframe.studies.summary`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .query import (
    AGGREGATIONS,
    BASE_FIELDS,
    Column,
    Condition,
    Field,
    TableSpecError,
    aggregate,
    condition_values,
    field_values,
    parse_column,
    parse_condition,
    parse_field,
)
from .solutions import solutions_table
from .table_cells import cell, cells, filtered_runs, row_groups
from .table_spec import BUILTIN_TABLES, BuiltTable, ReportSpec, TableSpec, parse_report


def build_table(runs: Any, spec: TableSpec, make_problem: Callable[[str], Any] | None = None) -> BuiltTable:
    """Compute ``spec`` from a report's runs (one study's)."""
    import pandas as pd

    runs = filtered_runs(runs, spec.where)
    if spec.kind == "solutions":
        return solutions_table(runs, spec, make_problem)
    rows = []
    across = [k[0] for k, _ in row_groups(runs, (spec.across,))] if spec.across is not None and len(runs) else []
    columns = [f.label for f in spec.rows]
    if spec.across is None:
        columns += [c.label for c in spec.columns]
    else:
        columns += [_across_label(c, v, len(spec.columns)) for v in across for c in spec.columns]
    for key, group in row_groups(runs, spec.rows) if len(runs) else []:
        row = {f.label: k for f, k in zip(spec.rows, key, strict=True)}
        if spec.across is None:
            row.update(cells(group, spec.columns))
        else:
            values = field_values(group, spec.across).tolist()
            for v in across:
                sub = group[[x == v for x in values]]
                row.update(
                    {_across_label(c, v, len(spec.columns)): cell(sub, c) if len(sub) else None for c in spec.columns}
                )
        rows.append(row)
    return BuiltTable(spec, [("", pd.DataFrame(rows, columns=columns))])


def _across_label(column: Column, value: Any, n_columns: int) -> str:
    return str(value) if n_columns == 1 else f"{column.label} {value}"


__all__ = [
    "AGGREGATIONS",
    "BASE_FIELDS",
    "BUILTIN_TABLES",
    "BuiltTable",
    "Column",
    "Condition",
    "Field",
    "ReportSpec",
    "TableSpec",
    "TableSpecError",
    "aggregate",
    "build_table",
    "condition_values",
    "field_values",
    "parse_column",
    "parse_condition",
    "parse_field",
    "parse_report",
]
