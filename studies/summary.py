"""A study's closing summary: lines of text whose figures are computed from the study's runs.

A study file may end its printed output with a few lines that say what the run reproduced and
where it differs from a paper; every figure in them is a placeholder filled from the runs, so
the summary cannot drift from the results::

    [report]
    summary = [
        "Table 2: the paper's step count from its printed x(1) in {frac(nit == tags.paper_steps)} rows",
        "Michalewicz(5) solved in {frac(success where problem == 'Michalewicz (5)')} runs (paper: all)",
        "Table 5: {rows(table5)} distinct solutions; paper row 5 is {cell(table5, 2, 5, max |diff|):.2f} deg off",
    ]

Placeholders (in braces; ``{{`` and ``}}`` are literal braces), each optionally followed by
``:format`` (a Python format spec such as ``.3g``; numbers default to ``.4g``):

``{aggregation(field [op value] [where condition])}``
    a column of the report tables' language (:mod:`optframe.studies.tables`) over all the
    study's runs, e.g. ``{frac(success)}`` ("k/n"), ``{median(extra.angle_error_deg where tags.k == 6)}``.
``{rows(TABLE)}``
    the number of rows of the study's custom table ``TABLE`` (its first part: for a
    ``kind = "solutions"`` table, the distinct solutions of the first row group).
``{cell(TABLE, PART, ROW, COLUMN)}``
    one cell of a custom table: part ``PART`` (1 is the first; a solutions table with
    references has the solutions as part 1 and the reference rows as part 2), row ``ROW`` (from 1),
    column ``COLUMN`` (its label, unquoted).

A suite file (``include``) may carry ``[report] summary`` too: plain lines (no placeholders),
printed after its studies' lines, e.g. where the full explanation is.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .query import Column, TableSpecError, parse_column
from .table_cells import cells

_PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([^{}]*)\}")
_FORMAT = re.compile(r"[<>^=]?[+\- ]?#?0?\d*,?(\.\d+)?[bcdeEfFgGnosxX%]?\Z")
_TABLE_REF = re.compile(r"\s*(rows|cell)\s*\((.*)\)\s*\Z", re.S)


@dataclass(frozen=True)
class Placeholder:
    """One ``{...}`` of a summary line: an aggregation over runs, or a table's row count or cell."""

    text: str
    kind: str  # "column", "rows" or "cell"
    column: Column | None = None
    table: str = ""
    part: int = 1
    row: int = 1
    label: str = ""
    fmt: str = ""

    @property
    def tables(self) -> tuple[str, ...]:
        return (self.table,) if self.kind != "column" else ()


def _split_format(text: str) -> tuple[str, str]:
    """``"mean(fun):.3g"`` -> (``"mean(fun)"``, ``".3g"``); a colon inside the expression stays."""
    body, sep, fmt = text.rpartition(":")
    if sep and _FORMAT.match(fmt.strip()) and body.rstrip().endswith(")"):
        return body, fmt.strip()
    return text, ""


def _positive(text: str, what: str, where: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise TableSpecError(f"{where}: {what} {text.strip()!r} must be a whole number from 1") from None
    if value < 1:
        raise TableSpecError(f"{where}: {what} {value} must be a whole number from 1")
    return value


def parse_placeholder(text: str) -> Placeholder:
    """One placeholder's text (without its braces), validated."""
    body, fmt = _split_format(text)
    ref = _TABLE_REF.match(body)
    if ref is None:
        return Placeholder(text, "column", column=parse_column(text, body), fmt=fmt)
    kind, args = ref.group(1), [a.strip() for a in ref.group(2).split(",", 3)]
    if kind == "rows":
        if len(args) != 1 or not args[0]:
            raise TableSpecError(f"{{{text}}}: rows(TABLE) takes one table name")
        return Placeholder(text, "rows", table=args[0], fmt=fmt)
    if len(args) != 4 or not args[0] or not args[3]:
        raise TableSpecError(f"{{{text}}}: cell(TABLE, PART, ROW, COLUMN) takes four arguments")
    return Placeholder(
        text,
        "cell",
        table=args[0],
        part=_positive(args[1], "part", f"{{{text}}}"),
        row=_positive(args[2], "row", f"{{{text}}}"),
        label=args[3],
        fmt=fmt,
    )


def parse_line(line: Any) -> list[str | Placeholder]:
    """A summary line as literal text and placeholders, in order."""
    if not isinstance(line, str):
        raise TableSpecError(f"{line!r} must be a string (a line of the summary)")
    parts: list[str | Placeholder] = []
    last = 0
    for m in _PLACEHOLDER.finditer(line):
        parts.append(line[last : m.start()])
        token = m.group(0)
        parts.append(token[0] if token in ("{{", "}}") else parse_placeholder(m.group(1)))
        last = m.end()
    rest = line[last:]
    if "{" in rest or "}" in rest:
        raise TableSpecError(f"{line!r}: an unmatched brace (write {{{{ or }}}} for a literal one)")
    parts.append(rest)
    return [p for p in parts if p != ""]


def _text(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return format(str(value), fmt) if fmt and not re.search(r"[bcdeEfFgGnoxX%]", fmt) else str(value)
    return format(value, fmt or (".4g" if isinstance(value, float) else "d"))


def _table_value(p: Placeholder, tables: Mapping[str, Any]) -> Any:
    if p.table not in tables:
        names = ", ".join(sorted(tables)) or "none"
        raise TableSpecError(f"{{{p.text}}}: the study has no table {p.table!r} (its tables: {names})")
    parts = tables[p.table].parts
    if p.kind == "rows":
        return len(parts[0][1]) if parts else 0
    if p.part > len(parts) or parts[p.part - 1][1].empty:
        return None  # a small run without that part (no accepted run): shown as n/a
    df = parts[p.part - 1][1]
    if p.label not in df.columns:
        raise TableSpecError(
            f"{{{p.text}}}: table {p.table!r} has no column {p.label!r} "
            f"(its columns: {', '.join(map(str, df.columns))})"
        )
    if p.row > len(df):
        return None  # fewer rows than the line expects (a small run): shown as n/a
    return df.iloc[p.row - 1][p.label]


def cell_value(runs: Any, column: Column) -> Any:
    """The column's aggregate over ``runs``, exactly as a table cell computes it."""
    return cells(runs, (column,))[column.label]


def render_line(parts: Sequence[str | Placeholder], runs: Any, tables: Mapping[str, Any]) -> str:
    """A parsed line with every placeholder computed from ``runs`` (one study's) and its built tables."""
    out = []
    for p in parts:
        if isinstance(p, str):
            out.append(p)
        elif p.kind == "column":
            assert p.column is not None
            out.append(_text(cell_value(runs, p.column), p.fmt))
        else:
            out.append(_text(_table_value(p, tables), p.fmt))
    return "".join(out)


def render_summary(lines: Sequence[str], runs: Any, tables: Mapping[str, Any]) -> list[str]:
    """Every line of a study's ``[report] summary`` with its figures filled in."""
    return [render_line(parse_line(line), runs, tables) for line in lines]


__all__ = ["Placeholder", "parse_line", "parse_placeholder", "render_line", "render_summary"]
