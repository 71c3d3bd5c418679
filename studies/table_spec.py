"""The ``[report]`` section of a study file, validated: which tables to print, and each custom
table's specification (:class:`TableSpec`), with the table built from it (:class:`BuiltTable`).
No pandas needed: study files are checked before anything runs. The format is described in
:mod:`optframe.studies.tables`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .query import Column, Condition, Field, TableSpecError, parse_column, parse_condition, parse_field
from .summary import parse_line

KINDS = ("summary", "solutions")
BUILTIN_TABLES = ("results", "targets")
REPORT_KEYS = ("print", "tables", "summary")
TABLE_KEYS = (
    "name",
    "title",
    "kind",
    "rows",
    "across",
    "columns",
    "where",
    "floatfmt",
    "tolerance",
    "degrees",
    "period",
    "reference",
    "match",
)
_TABLE_NAME = re.compile(r"[A-Za-z][\w\-]*\Z")


@dataclass(frozen=True)
class TableSpec:
    name: str
    title: str = ""
    kind: str = "summary"
    rows: tuple[Field, ...] = (Field("problem", "base", "problem"), Field("algorithm", "base", "algorithm"))
    columns: tuple[Column, ...] = ()
    where: Condition | None = None
    across: Field | None = None
    floatfmt: str = ".4g"
    tolerance: float = 1e-6
    degrees: bool = False
    period: float | None = None
    reference: tuple[tuple[float, ...], ...] = ()
    match: float | None = None


@dataclass(frozen=True)
class ReportSpec:
    """A study's ``[report]`` table: the tables to print after a run, and its custom tables."""

    tables: tuple[TableSpec, ...] = ()
    print: tuple[str, ...] | None = None  # None: every custom table
    summary: tuple[str, ...] = ()  # closing lines, figures computed from the runs (studies.summary)

    @property
    def printed(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tables) if self.print is None else self.print

    def table(self, name: str) -> TableSpec:
        for t in self.tables:
            if t.name == name:
                return t
        raise KeyError(name)


def parse_report(value: Any, fail: Callable[[str, str], None] | None = None, key: str = "report") -> ReportSpec:
    """Validate a ``[report]`` table; every problem goes to ``fail(key, message)`` (default: raise)."""

    def _fail(k: str, msg: str) -> None:
        if fail is None:
            raise TableSpecError(f"{k}: {msg}")
        fail(k, msg)

    if value is None:
        return ReportSpec()
    if not isinstance(value, dict):
        _fail(key, f"{value!r} must be a table with print and tables")
        return ReportSpec()
    from optframe.errors import suggest

    for k in value:
        if k not in REPORT_KEYS:
            _fail(f"{key}.{k}", suggest(k, REPORT_KEYS, "key"))
    tables_value = value.get("tables", [])
    tables: list[TableSpec] = []
    if not isinstance(tables_value, list) or not all(isinstance(t, dict) for t in tables_value):
        _fail(f"{key}.tables", "must be a list of tables ([[report.tables]] entries)")
    else:
        for i, t in enumerate(tables_value):
            spec = _table(t, f"{key}.tables[{i}]", _fail)
            if spec is not None:
                if any(s.name == spec.name for s in tables):
                    _fail(f"{key}.tables[{i}].name", f"{spec.name!r} is used twice")
                tables.append(spec)
    printed = value.get("print")
    if printed is not None:
        names = {t.name for t in tables} | set(BUILTIN_TABLES)
        if not isinstance(printed, list) or not all(isinstance(p, str) for p in printed):
            _fail(f"{key}.print", f"{printed!r} must be a list of table names")
            printed = None
        else:
            for p in printed:
                if p not in names:
                    _fail(f"{key}.print", suggest(p, names, "table"))
            printed = tuple(printed)
    summary = _summary(value.get("summary", []), {t.name for t in tables}, f"{key}.summary", _fail)
    return ReportSpec(tuple(tables), printed, summary)


def _summary(lines: Any, tables: set[str], key: str, fail: Callable[[str, str], None]) -> tuple[str, ...]:
    """The ``summary`` lines, each parsed once so a bad placeholder fails before anything runs."""
    if not isinstance(lines, list) or not all(isinstance(line, str) for line in lines):
        fail(key, f"{lines!r} must be a list of lines (strings)")
        return ()
    good = []
    for i, line in enumerate(lines):
        try:
            parts = parse_line(line)
        except TableSpecError as exc:
            fail(f"{key}[{i}]", str(exc))
            continue
        unknown = [t for p in parts if not isinstance(p, str) for t in p.tables if t not in tables]
        if unknown:
            fail(
                f"{key}[{i}]",
                f"no table {unknown[0]!r} in this study's [report] (its tables: {', '.join(sorted(tables)) or 'none'})",
            )
            continue
        good.append(line)
    return tuple(good)


def _table(t: dict[str, Any], key: str, fail: Callable[[str, str], None]) -> TableSpec | None:
    from optframe.errors import suggest

    ok = True

    def bad(k: str, msg: str) -> None:
        nonlocal ok
        ok = False
        fail(k, msg)

    for k in t:
        if k not in TABLE_KEYS:
            bad(f"{key}.{k}", suggest(k, TABLE_KEYS, "key"))
    name = t.get("name")
    if not isinstance(name, str) or not _TABLE_NAME.match(name) or name in BUILTIN_TABLES:
        bad(
            f"{key}.name",
            f"{name!r}: every table needs a name (letters, digits, '_', '-'; not {' or '.join(BUILTIN_TABLES)})",
        )
    kind = t.get("kind", "summary")
    if kind not in KINDS:
        bad(f"{key}.kind", f"{kind!r} must be one of {', '.join(map(repr, KINDS))}")
    title = t.get("title", "")
    if not isinstance(title, str):
        bad(f"{key}.title", f"{title!r} must be a string")
    out = _table_fields(t, key, kind, bad)
    fmt = t.get("floatfmt", ".4g")
    try:
        format(1.5, fmt)
    except (TypeError, ValueError):
        bad(f"{key}.floatfmt", f"{fmt!r} is not a number format such as '.4g' or '.4f'")
    out.update(_solution_options(t, key, kind, bad))
    if not ok:
        return None
    assert isinstance(name, str)  # a missing or bad name has failed the checks above
    return TableSpec(name=name, title=title, kind=kind, floatfmt=fmt, **out)


def _table_fields(t: dict[str, Any], key: str, kind: str, bad: Callable[[str, str], None]) -> dict[str, Any]:
    """A table's ``rows``, ``columns``, ``where`` and ``across``, parsed (problems go to ``bad``)."""
    out: dict[str, Any] = {}
    rows = t.get("rows")
    if rows is not None:
        if not isinstance(rows, list) or not rows:
            bad(f"{key}.rows", f"{rows!r} must be a non-empty list of fields")
        else:
            try:
                out["rows"] = tuple(parse_field(r) for r in rows)
            except TableSpecError as exc:
                bad(f"{key}.rows", str(exc))
    columns = t.get("columns", {})
    if not isinstance(columns, dict) or (not columns and kind == "summary"):
        bad(f"{key}.columns", 'must be a table of label = "aggregation(field)" (e.g. "f mean" = "mean(fun)")')
    else:
        cols = []
        for label, text in columns.items():
            try:
                cols.append(parse_column(label, text))
            except TableSpecError as exc:
                bad(f"{key}.columns.{label}", str(exc))
        out["columns"] = tuple(cols)
    if "where" in t:
        try:
            out["where"] = parse_condition(t["where"])
        except TableSpecError as exc:
            bad(f"{key}.where", str(exc))
    if "across" in t:
        if kind != "summary":
            bad(f"{key}.across", 'belongs to a table of kind = "summary"')
        else:
            try:
                out["across"] = parse_field(t["across"])
            except TableSpecError as exc:
                bad(f"{key}.across", str(exc))
    return out


def _solution_options(t: dict[str, Any], key: str, kind: str, bad: Callable[[str, str], None]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    only = [k for k in ("tolerance", "degrees", "period", "reference", "match") if k in t]
    if kind != "solutions":
        for k in only:
            bad(f"{key}.{k}", 'belongs to a table of kind = "solutions"')
        return out
    for k in ("tolerance", "period", "match"):
        if k in t:
            v = t[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0 or math.isinf(v):
                bad(f"{key}.{k}", f"{v!r} must be a positive number")
            else:
                out[k] = float(v)
    if "degrees" in t:
        if not isinstance(t["degrees"], bool):
            bad(f"{key}.degrees", f"{t['degrees']!r} must be true or false")
        else:
            out["degrees"] = t["degrees"]
    if "reference" in t:
        ref = t["reference"]
        good = (
            isinstance(ref, list)
            and ref
            and all(isinstance(r, list) and r for r in ref)
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for r in ref for v in r)
            and len({len(r) for r in ref}) == 1
        )
        if not good:
            bad(f"{key}.reference", "must be a list of points of equal length (lists of numbers)")
        else:
            out["reference"] = tuple(tuple(float(v) for v in r) for r in ref)
    return out


@dataclass
class BuiltTable:
    """A custom table computed from runs: one or more DataFrames (a solutions table has two per group)."""

    spec: TableSpec
    parts: list[tuple[str, Any]] = field(default_factory=list)  # (subtitle, DataFrame)

    def to_markdown(self, level: int = 3) -> str:
        head = "#" * level + " " + (self.spec.title or self.spec.name)
        out = [head + "\n"]
        for subtitle, df in self.parts:
            if subtitle:
                out.append(f"{subtitle}\n")
            if df.empty:
                out.append("(no runs)\n")
            else:
                # coordinates of points keep 4 decimals (like the papers' tables); the rest floatfmt
                fmt = [".4f" if str(c) in self.coordinate_columns else self.spec.floatfmt for c in df.columns]
                out.append(df.to_markdown(index=False, floatfmt=fmt) + "\n")
        return "\n".join(out)

    @property
    def coordinate_columns(self) -> set[str]:
        if self.spec.kind != "solutions":
            return set()
        return {c for _, df in self.parts for c in map(str, df.columns) if re.fullmatch(r"x\d+( \(deg\))?", c)}
