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
    into true/false first; ``mean(time where success)`` aggregates over the runs that satisfy the
    condition after ``where``. Missing values (a failed run, a stage a chain does not have) are
    skipped.

``kind = "solutions"``: the distinct final points ``x`` of the runs (after ``where``), per row
group. Points within ``tolerance`` (max absolute coordinate difference, in the displayed units)
are one solution; ``degrees = true`` shows radians as degrees and compares them modulo 360
(``period`` sets another period). The columns aggregate over the runs of each solution.
``reference = [[...], ...]`` lists known points (in the displayed units, e.g. a paper's table):
each is matched to its nearest solution (``match``: the largest difference called a match), and
is itself evaluated by the problem, so the same columns show its own errors.

The parser here needs no pandas (study files are validated before anything runs); the tables are
computed by :func:`build_table` from a report's runs.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

BASE_FIELDS = ("study", "problem", "algorithm", "repetition", "algorithm_spec", "problem_spec", "n", "fun",
               "f_star", "gap", "nfev", "njev", "nit", "success", "stop_reason", "message", "time", "wall_time",
               "failed", "error_type", "tolerance", "within_tolerance")
STAGE_ATTRS = ("spec", "fun", "nfev", "njev", "nit", "time", "stop_reason", "success")
PREFIXES = ("extra", "tags", "stopping")
AGGREGATIONS = ("count", "mean", "median", "min", "max", "std", "sum", "rate", "frac", "first", "counts")
KINDS = ("summary", "solutions")
BUILTIN_TABLES = ("results", "targets")
REPORT_KEYS = ("print", "tables")
TABLE_KEYS = ("name", "title", "kind", "rows", "across", "columns", "where", "floatfmt",
              "tolerance", "degrees", "period", "reference", "match")
_OPS = ("<=", ">=", "==", "!=", "<", ">")  # two-character operators first: "<=" is no "<"
_OPERATORS: dict[str, Callable[[Any, Any], Any]] = {"<": operator.lt, "<=": operator.le, ">": operator.gt,
                                                    ">=": operator.ge, "==": operator.eq, "!=": operator.ne}
_STAGE = re.compile(r"stages\[(-?\d+)\]\.(\w+)\Z")
_DOTTED = re.compile(r"(\w+)\.([\w\-]+)\Z")
_COLUMN = re.compile(r"\s*(\w+)\s*\((.*)\)\s*\Z", re.S)
_TABLE_NAME = re.compile(r"[A-Za-z][\w\-]*\Z")


class TableSpecError(ValueError):
    """A report table that cannot be built (the message names the bad part)."""


# ---------------------------------------------------------------------- fields and conditions
@dataclass(frozen=True)
class Field:
    """One value of a run: a base column, a stage attribute, or a key of extra, tags or stopping."""

    text: str
    kind: str  # "base", "stage", or one of PREFIXES
    name: str
    index: int = 0

    @property
    def label(self) -> str:
        """Column header: a tag's or metric's own name (``tags.lambda``: ``lambda``), else the text."""
        return self.name if self.kind in PREFIXES else self.text


@dataclass(frozen=True)
class Condition:
    """A field, optionally compared with a constant (then its value is true or false)."""

    field: Field
    op: str | None = None
    value: Any = None

    @property
    def text(self) -> str:
        return self.field.text if self.op is None else f"{self.field.text} {self.op} {self.value!r}"


@dataclass(frozen=True)
class Column:
    label: str
    agg: str
    cond: Condition
    only: Condition | None = None  # "agg(field where condition)": over the runs that satisfy it


def parse_field(text: str) -> Field:
    if not isinstance(text, str) or not text.strip():
        raise TableSpecError(f"{text!r} is not a field name")
    t = text.strip()
    if t in BASE_FIELDS:
        return Field(t, "base", t)
    m = _STAGE.match(t)
    if m:
        if m.group(2) not in STAGE_ATTRS:
            raise TableSpecError(f"{t!r}: unknown stage attribute {m.group(2)!r} (one of {', '.join(STAGE_ATTRS)})")
        return Field(t, "stage", m.group(2), int(m.group(1)))
    m = _DOTTED.match(t)
    if m and m.group(1) in PREFIXES:
        return Field(t, m.group(1), m.group(2))
    raise TableSpecError(f"unknown field {t!r}: use one of {', '.join(BASE_FIELDS)}, "
                         f"stages[i].<{'|'.join(STAGE_ATTRS)}>, or extra.<key>, tags.<key>, stopping.<key>")


def _literal(text: str) -> Any:
    t = text.strip()
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"":
        return t[1:-1]
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        pass
    if not t:
        raise TableSpecError("a comparison needs a value on its right-hand side")
    return t  # a bare word: a string


def parse_condition(text: str) -> Condition:
    if not isinstance(text, str):
        raise TableSpecError(f"{text!r} must be a string such as \"success\" or \"gap <= 1e-6\"")
    for op in _OPS:
        if op in text:
            left, right = text.split(op, 1)
            value = _literal(right)
            if op in ("<", "<=", ">", ">=") and (isinstance(value, (str, bool))):
                raise TableSpecError(f"{text!r}: {op} compares with a number, got {value!r}")
            return Condition(parse_field(left), op, value)
    return Condition(parse_field(text))


def parse_column(label: str, text: Any) -> Column:
    if not isinstance(text, str):
        raise TableSpecError(f"{text!r} must be a string such as \"mean(fun)\"")
    m = _COLUMN.match(text)
    if not m:
        raise TableSpecError(f"{text!r} is not aggregation(field), e.g. \"mean(fun)\" or \"frac(gap <= 1e-6)\"")
    agg = m.group(1)
    if agg not in AGGREGATIONS:
        raise TableSpecError(f"{text!r}: unknown aggregation {agg!r} (one of {', '.join(AGGREGATIONS)})")
    inner, _, only = m.group(2).partition(" where ")
    return Column(label, agg, parse_condition(inner), parse_condition(only) if only.strip() else None)


# ---------------------------------------------------------------------- table specs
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
    from ..errors import suggest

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
    return ReportSpec(tuple(tables), printed)


def _table(t: dict[str, Any], key: str, fail: Callable[[str, str], None]) -> TableSpec | None:
    from ..errors import suggest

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
        bad(f"{key}.name", f"{name!r}: every table needs a name (letters, digits, '_', '-'; not "
                           f"{' or '.join(BUILTIN_TABLES)})")
    kind = t.get("kind", "summary")
    if kind not in KINDS:
        bad(f"{key}.kind", f"{kind!r} must be one of {', '.join(map(repr, KINDS))}")
    title = t.get("title", "")
    if not isinstance(title, str):
        bad(f"{key}.title", f"{title!r} must be a string")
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
        bad(f"{key}.columns", "must be a table of label = \"aggregation(field)\" (e.g. \"f mean\" = \"mean(fun)\")")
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
            bad(f"{key}.across", "belongs to a table of kind = \"summary\"")
        else:
            try:
                out["across"] = parse_field(t["across"])
            except TableSpecError as exc:
                bad(f"{key}.across", str(exc))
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


def _solution_options(t: dict[str, Any], key: str, kind: str, bad: Callable[[str, str], None]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    only = [k for k in ("tolerance", "degrees", "period", "reference", "match") if k in t]
    if kind != "solutions":
        for k in only:
            bad(f"{key}.{k}", "belongs to a table of kind = \"solutions\"")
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
        good = (isinstance(ref, list) and ref and all(isinstance(r, list) and r for r in ref)
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for r in ref for v in r)
                and len({len(r) for r in ref}) == 1)
        if not good:
            bad(f"{key}.reference", "must be a list of points of equal length (lists of numbers)")
        else:
            out["reference"] = tuple(tuple(float(v) for v in r) for r in ref)
    return out


# ---------------------------------------------------------------------- values of runs (pandas)
def _tolerance(tags: Any, stopping: Any) -> float:
    tags, stopping = tags or {}, stopping or {}
    value = tags.get("tolerance", stopping.get("target_gap"))
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 else math.nan


def field_values(runs: Any, f: Field) -> Any:
    """The field's value for every run, as a pandas Series aligned with ``runs`` (None/NaN: missing)."""
    import pandas as pd

    if f.kind == "base":
        if f.name == "gap":
            return (runs["fun"] - runs["f_star"]).abs()
        if f.name == "tolerance":
            return pd.Series([_tolerance(t, s) for t, s in zip(runs["tags"], runs["stopping"], strict=True)],
                             index=runs.index)
        if f.name == "within_tolerance":
            tol = field_values(runs, Field("tolerance", "base", "tolerance"))
            gap = (runs["fun"] - runs["f_star"]).abs()
            return pd.Series([bool(g <= t) if not (math.isnan(t) or math.isnan(g)) else None
                              for g, t in zip(gap, tol, strict=True)], index=runs.index, dtype=object)
        if f.name in ("success", "failed"):
            return pd.Series([None if v is None or (isinstance(v, float) and math.isnan(v)) else bool(v)
                              for v in runs[f.name]], index=runs.index, dtype=object)
        return runs[f.name]
    if f.kind == "stage":
        def stage(stages: Any) -> Any:
            if not stages or not -len(stages) <= f.index < len(stages):
                return None
            return stages[f.index].get(f.name)
        return pd.Series([stage(s) for s in runs["stages"]], index=runs.index, dtype=object)
    return pd.Series([(d or {}).get(f.name) for d in runs[f.kind]], index=runs.index, dtype=object)


def condition_values(runs: Any, cond: Condition) -> Any:
    import pandas as pd

    values = field_values(runs, cond.field)
    if cond.op is None:
        return values
    fn = _OPERATORS[cond.op]

    def one(v: Any) -> Any:
        if _missing(v):
            return None
        try:
            return bool(fn(v, cond.value))
        except TypeError:
            return None
    return pd.Series([one(v) for v in values], index=runs.index, dtype=object)


def _missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def aggregate(values: Sequence[Any], agg: str) -> Any:
    """One cell: ``agg`` over the present values."""
    import numpy as np

    present = [v for v in values if not _missing(v)]
    if agg == "count":
        return len(present)
    if agg == "first":
        return present[0] if present else None
    if agg == "counts":
        counts: dict[Any, int] = {}
        for v in present:
            counts[v] = counts.get(v, 0) + 1
        return ", ".join(f"{k} {n}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    if agg in ("rate", "frac"):
        hits = sum(bool(v) for v in present)
        if agg == "frac":
            return f"{hits}/{len(present)}" if present else None
        return hits / len(present) if present else math.nan
    try:
        arr = np.asarray(present, dtype=float)
    except (TypeError, ValueError):
        raise TableSpecError(f"{agg} needs numbers, got {present[:3]!r}") from None
    if arr.size == 0 or (agg == "std" and arr.size < 2):
        return math.nan
    aggregations: dict[str, Callable[[Any], Any]] = {"mean": np.mean, "median": np.median, "min": np.min,
                                                     "max": np.max, "sum": np.sum, "std": lambda a: np.std(a, ddof=1)}
    fn = aggregations[agg]
    return float(fn(arr))


def _groups(runs: Any, rows: Sequence[Field]) -> list[tuple[tuple[Any, ...], Any]]:
    """Row groups in the order their first run appears (runs come in the study file's order)."""
    keys = [tuple(field_values(runs, f).tolist()) for f in rows]
    order: dict[tuple[Any, ...], list[int]] = {}
    for i, key in enumerate(zip(*keys, strict=True)):
        order.setdefault(tuple(None if _missing(k) else k for k in key), []).append(i)
    return [(key, runs.iloc[idx]) for key, idx in order.items()]


def _filtered(runs: Any, where: Condition | None) -> Any:
    if where is None or runs.empty:
        return runs
    keep = condition_values(runs, where)
    return runs[[bool(v) if not _missing(v) else False for v in keep]]


def _cell(group: Any, c: Column) -> Any:
    return aggregate(condition_values(_filtered(group, c.only), c.cond).tolist(), c.agg)


def _cells(group: Any, columns: Sequence[Column]) -> dict[str, Any]:
    return {c.label: _cell(group, c) for c in columns}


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


def build_table(runs: Any, spec: TableSpec, make_problem: Callable[[str], Any] | None = None) -> BuiltTable:
    """Compute ``spec`` from a report's runs (one study's)."""
    import pandas as pd

    runs = _filtered(runs, spec.where)
    if spec.kind == "solutions":
        return _solutions(runs, spec, make_problem)
    rows = []
    across = [k[0] for k, _ in _groups(runs, (spec.across,))] if spec.across is not None and len(runs) else []
    columns = [f.label for f in spec.rows]
    if spec.across is None:
        columns += [c.label for c in spec.columns]
    else:
        columns += [_across_label(c, v, len(spec.columns)) for v in across for c in spec.columns]
    for key, group in _groups(runs, spec.rows) if len(runs) else []:
        row = {f.label: k for f, k in zip(spec.rows, key, strict=True)}
        if spec.across is None:
            row.update(_cells(group, spec.columns))
        else:
            values = field_values(group, spec.across).tolist()
            for v in across:
                sub = group[[x == v for x in values]]
                row.update({_across_label(c, v, len(spec.columns)): _cell(sub, c) if len(sub) else None
                            for c in spec.columns})
        rows.append(row)
    return BuiltTable(spec, [("", pd.DataFrame(rows, columns=columns))])


def _across_label(column: Column, value: Any, n_columns: int) -> str:
    return str(value) if n_columns == 1 else f"{column.label} {value}"


# ---------------------------------------------------------------------- solutions
def _display(X: Any, spec: TableSpec) -> Any:
    import numpy as np

    return np.degrees(X) if spec.degrees else np.asarray(X, dtype=float)


def _distance(A: Any, b: Any, period: float | None) -> Any:
    """Max absolute coordinate difference between the rows of ``A`` and ``b`` (wrapped by ``period``)."""
    import numpy as np

    d = np.asarray(A, dtype=float) - np.asarray(b, dtype=float)
    if period:
        d = (d + period / 2) % period - period / 2
    return np.abs(d).max(axis=-1)


def _clusters(X: Any, tol: float, period: float | None) -> list[list[int]]:
    """Greedy clustering of points already sorted best-first: a point joins the first cluster
    whose first (best) point is within ``tol``.
    """
    reps: list[int] = []
    members: list[list[int]] = []
    for i in range(len(X)):
        if reps:
            d = _distance(X[reps], X[i], period)
            j = int(d.argmin())
            if d[j] <= tol:
                members[j].append(i)
                continue
        reps.append(i)
        members.append([i])
    return members


def _solutions(runs: Any, spec: TableSpec, make_problem: Callable[[str], Any] | None) -> BuiltTable:
    import numpy as np
    import pandas as pd

    built = BuiltTable(spec)
    period = spec.period if spec.period is not None else (360.0 if spec.degrees else None)
    groups = _groups(runs, spec.rows) if len(runs) else []
    if not groups:
        built.parts.append(("", pd.DataFrame()))
    for key, group in groups:
        group = group[[x is not None for x in group["x"]]].sort_values("fun", kind="stable")
        label = ", ".join(f"{f.label} {k}" for f, k in zip(spec.rows, key, strict=True))
        if group.empty:
            built.parts.append((f"{label}: no runs", pd.DataFrame()))
            continue
        X = _display(np.array(group["x"].tolist(), dtype=float), spec)
        clusters = _clusters(X, spec.tolerance, period)
        ref = np.array(spec.reference, dtype=float) if spec.reference else np.empty((0, X.shape[1]))
        if ref.size and ref.shape[1] != X.shape[1]:
            raise TableSpecError(f"table {spec.name!r}: reference points have {ref.shape[1]} coordinates, "
                                 f"the runs' points {X.shape[1]}")
        reps = np.array([X[c[0]] for c in clusters])
        nearest = [int(_distance(reps, r, period).argmin()) for r in ref]
        matched = [n for n, r in zip(nearest, ref, strict=True)
                   if spec.match is None or float(_distance(reps[n], r, period)) <= spec.match]
        # solutions numbered like the reference rows they match, then the others
        order = list(dict.fromkeys(matched)) + [i for i in range(len(clusters)) if i not in matched]
        number = {c: n + 1 for n, c in enumerate(order)}
        rows = []
        for c in order:
            sub = group.iloc[clusters[c]]
            rows.append({"#": number[c], **_coords(reps[c], spec), "runs": len(sub), **_cells(sub, spec.columns)})
        n_runs = len(group)
        built.parts.append((f"{label}: {len(clusters)} distinct points from {n_runs} runs "
                            f"(within {spec.tolerance:g}{' deg' if spec.degrees else ''} = one point)",
                            pd.DataFrame(rows)))
        if len(ref):
            built.parts.append(("Reference points: the nearest point found, and the reference's own values",
                                _reference_rows(group, ref, reps, nearest, number, spec, period, make_problem)))
    return built


def _coords(x: Any, spec: TableSpec) -> dict[str, float]:
    unit = " (deg)" if spec.degrees else ""
    return {f"x{i + 1}{unit}": float(v) for i, v in enumerate(x)}


def _reference_rows(group: Any, ref: Any, reps: Any, nearest: list[int], number: dict[int, int], spec: TableSpec,
                    period: float | None, make_problem: Callable[[str], Any] | None) -> Any:
    """One row per reference point: nearest solution, its distance, and the point's own values
    (the problem evaluates it as if a run had ended there).
    """
    import pandas as pd

    pseudo = _pseudo_runs(group, ref, spec, make_problem)
    rows = []
    for i, r in enumerate(ref):
        dist = float(_distance(reps[nearest[i]], r, period))
        row: dict[str, Any] = {"ref": i + 1, **_coords(r, spec), "nearest #": number[nearest[i]],
                               "max |diff|": dist}
        if spec.match is not None:
            row[f"within {spec.match:g}"] = "yes" if dist <= spec.match else "no"
        if pseudo is not None:
            row.update(_cells(pseudo.iloc[[i]], spec.columns))
        rows.append(row)
    df = pd.DataFrame(rows)
    # columns about the runs' stages mean nothing for a reference point: drop the empty ones
    empty = [c.label for c in spec.columns if c.label in df and all(_missing(v) for v in df[c.label])]
    return df.drop(columns=empty)


def _pseudo_runs(group: Any, ref: Any, spec: TableSpec, make_problem: Callable[[str], Any] | None) -> Any:
    import numpy as np
    import pandas as pd

    if make_problem is None:
        return None
    first = group.iloc[0]
    try:
        problem = make_problem(first["problem_spec"])
    except Exception:  # e.g. a study plugin this process has not loaded: show the distances only
        return None
    X = np.radians(ref) if spec.degrees else np.asarray(ref, dtype=float)
    fun = np.asarray(problem.evaluate(X), dtype=float).reshape(-1)
    metrics = getattr(problem, "run_metrics", None)
    rows = []
    for x, f in zip(X, fun, strict=True):
        rows.append({**first.to_dict(), "x": x.tolist(), "fun": float(f), "success": bool(problem.judge(x, float(f))),
                     "extra": metrics(x) if callable(metrics) else None, "stages": None, "nfev": None, "njev": None,
                     "nit": None, "time": None, "stop_reason": None})
    return pd.DataFrame(rows)


__all__ = ["AGGREGATIONS", "BASE_FIELDS", "BUILTIN_TABLES", "BuiltTable", "Column", "Condition", "Field",
           "ReportSpec", "TableSpec", "TableSpecError", "aggregate", "build_table", "condition_values", "field_values",
           "parse_column", "parse_condition", "parse_field", "parse_report"]
