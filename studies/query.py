"""The report tables' small query language: fields of a run, conditions, aggregations.

``parse_field``, ``parse_condition`` and ``parse_column`` read the text of a study file's
``[report]`` (no pandas needed); ``field_values``, ``condition_values`` and ``aggregate``
evaluate them on a report's runs. The language is described in :mod:`optframe.studies.tables`.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from optframe.errors import OptframeError

BASE_FIELDS = (
    "study",
    "problem",
    "algorithm",
    "repetition",
    "algorithm_spec",
    "problem_spec",
    "n",
    "fun",
    "f_star",
    "gap",
    "nfev",
    "njev",
    "nit",
    "success",
    "stop_reason",
    "message",
    "time",
    "wall_time",
    "failed",
    "error_type",
    "tolerance",
    "within_tolerance",
)
STAGE_ATTRS = ("spec", "fun", "nfev", "njev", "nit", "time", "stop_reason", "success")
PREFIXES = ("extra", "tags", "stopping")
AGGREGATIONS = ("count", "mean", "median", "min", "max", "std", "sum", "rate", "frac", "first", "counts")
_OPS = ("<=", ">=", "==", "!=", "<", ">")  # two-character operators first: "<=" is no "<"
_OPERATORS: dict[str, Callable[[Any, Any], Any]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}
_STAGE = re.compile(r"stages\[(-?\d+)\]\.(\w+)\Z")
_DOTTED = re.compile(r"(\w+)\.([\w\-]+)\Z")
_COLUMN = re.compile(r"\s*(\w+)\s*\((.*)\)\s*\Z", re.S)


class TableSpecError(OptframeError, ValueError):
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
        if self.op is None:
            return self.field.text
        other = self.value.text if isinstance(self.value, Field) else repr(self.value)
        return f"{self.field.text} {self.op} {other}"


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
    raise TableSpecError(
        f"unknown field {t!r}: use one of {', '.join(BASE_FIELDS)}, "
        f"stages[i].<{'|'.join(STAGE_ATTRS)}>, or extra.<key>, tags.<key>, stopping.<key>"
    )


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


def _field_or_literal(text: str) -> Any:
    """The right-hand side of a comparison: another field of the same run when it is written as a
    stage attribute or a dotted ``extra.``/``tags.``/``stopping.`` name (``nit == tags.paper_steps``),
    else a constant.
    """
    t = text.strip()
    dotted = _DOTTED.match(t)
    if _STAGE.match(t) or (dotted and dotted.group(1) in PREFIXES):
        return parse_field(t)
    return _literal(t)


def parse_condition(text: str) -> Condition:
    if not isinstance(text, str):
        raise TableSpecError(f'{text!r} must be a string such as "success" or "gap <= 1e-6"')
    for op in _OPS:
        if op in text:
            left, right = text.split(op, 1)
            value = _field_or_literal(right)
            if isinstance(value, Field):
                return Condition(parse_field(left), op, value)
            if op in ("<", "<=", ">", ">=") and (isinstance(value, (str, bool))):
                raise TableSpecError(f"{text!r}: {op} compares with a number, got {value!r}")
            return Condition(parse_field(left), op, value)
    return Condition(parse_field(text))


def parse_column(label: str, text: Any) -> Column:
    if not isinstance(text, str):
        raise TableSpecError(f'{text!r} must be a string such as "mean(fun)"')
    m = _COLUMN.match(text)
    if not m:
        raise TableSpecError(f'{text!r} is not aggregation(field), e.g. "mean(fun)" or "frac(gap <= 1e-6)"')
    agg = m.group(1)
    if agg not in AGGREGATIONS:
        raise TableSpecError(f"{text!r}: unknown aggregation {agg!r} (one of {', '.join(AGGREGATIONS)})")
    inner, _, only = m.group(2).partition(" where ")
    return Column(label, agg, parse_condition(inner), parse_condition(only) if only.strip() else None)


# ---------------------------------------------------------------------- table specs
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
            return pd.Series(
                [_tolerance(t, s) for t, s in zip(runs["tags"], runs["stopping"], strict=True)], index=runs.index
            )
        if f.name == "within_tolerance":
            tol = field_values(runs, Field("tolerance", "base", "tolerance"))
            gap = (runs["fun"] - runs["f_star"]).abs()
            return pd.Series(
                [bool(g <= t) if not (math.isnan(t) or math.isnan(g)) else None for g, t in zip(gap, tol, strict=True)],
                index=runs.index,
                dtype=object,
            )
        if f.name in ("success", "failed"):
            return pd.Series(
                [None if v is None or (isinstance(v, float) and math.isnan(v)) else bool(v) for v in runs[f.name]],
                index=runs.index,
                dtype=object,
            )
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
    if isinstance(cond.value, Field):  # field against field, run by run
        others = field_values(runs, cond.value).tolist()
    else:
        others = [cond.value] * len(values)

    def one(v: Any, w: Any) -> Any:
        if is_missing(v) or is_missing(w):
            return None
        try:
            return bool(fn(v, w))
        except TypeError:
            return None

    return pd.Series([one(v, w) for v, w in zip(values, others, strict=True)], index=runs.index, dtype=object)


def is_missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def aggregate(values: Sequence[Any], agg: str) -> Any:
    """One cell: ``agg`` over the present values."""
    import numpy as np

    present = [v for v in values if not is_missing(v)]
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
    aggregations: dict[str, Callable[[Any], Any]] = {
        "mean": np.mean,
        "median": np.median,
        "min": np.min,
        "max": np.max,
        "sum": np.sum,
        "std": lambda a: np.std(a, ddof=1),
    }
    fn = aggregations[agg]
    return float(fn(arr))
