"""Typed, documented, validated algorithm parameters.

Each algorithm declares a frozen dataclass of parameters whose fields are made with
:func:`param`; the base class checks types and ranges when an instance is built, so a spec
string like ``em(m=1.5)`` fails at once with a message naming the parameter and the value.
Field types: ``int``, ``float``, ``bool``, ``str``, ``Literal[...]``, ``X | None`` and tuples of
these (``tuple[float, ...]`` any length, ``tuple[float, float]`` fixed), which accept any
sequence of numbers (tuple, list, 1-D array) and apply the field's range to every item.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Literal, Union, get_args, get_origin

from .errors import ParameterError, suggest


def param(
    default: Any,
    doc: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> Any:
    """A parameter field: its default, a one-line doc (with the paper's symbol where there is one)
    and an optional range ``[low, high]`` (open at an end when ``low_open``/``high_open``).

    Parameters
    ----------
    default : object
        The default value.
    doc : str
        One line, shown by ``optframe list algorithms``.
    low, high : float, optional
        The range every value (every item of a tuple) must lie in.
    low_open, high_open : bool
        Exclude the end of the range.

    Returns
    -------
    dataclasses.Field
        A dataclass field carrying the doc and the range.
    """
    meta = {"doc": doc, "low": low, "high": high, "low_open": low_open, "high_open": high_open}
    return dataclasses.field(default=default, metadata=meta)


@dataclasses.dataclass(frozen=True)
class Params:
    """Base class of every parameters dataclass."""

    def __post_init__(self) -> None:
        hints = _hints(type(self))
        for f in dataclasses.fields(self):
            value = _coerce(getattr(self, f.name), hints[f.name], self._who(f.name))
            object.__setattr__(self, f.name, value)
            _check_range(value, f, self._who(f.name))

    @classmethod
    def _who(cls, name: str) -> str:
        return f"{cls.__qualname__}.{name}"

    @classmethod
    def build(cls, owner: str, **kwargs: Any) -> Params:
        """Instantiate from keyword arguments, naming ``owner`` and the valid choices on error."""
        names = [f.name for f in dataclasses.fields(cls)]
        for key in kwargs:
            if key not in names:
                raise ParameterError(f"{owner}: " + suggest(key, names, "parameter"))
        try:
            return cls(**kwargs)
        except ParameterError as exc:
            raise ParameterError(f"{owner}: {exc}") from None

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per parameter: name, type, default, doc (for ``optframe list``)."""
        hints = _hints(cls)
        return [
            {"name": f.name, "type": _type_name(hints[f.name]), "default": f.default, "doc": f.metadata.get("doc", "")}
            for f in dataclasses.fields(cls)
        ]


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """A parameters class's resolved annotations, once per class: a run of ``auto`` builds a dozen
    parameter sets (tests/benchmarks/test_params_overhead.py measures what the cache saves).
    """
    hints = _HINTS.get(cls)
    if hints is None:
        hints = _HINTS[cls] = typing.get_type_hints(cls)
    return hints


def _type_name(tp: Any) -> str:
    if get_origin(tp) is tuple:
        args = get_args(tp)
        inner = (
            f"{_type_name(args[0])}, ..."
            if len(args) == 2 and args[1] is Ellipsis
            else ", ".join(_type_name(a) for a in args)
        )
        return f"tuple[{inner}]"
    if get_origin(tp) is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    if get_origin(tp) is Union or str(get_origin(tp)) == "<class 'types.UnionType'>":
        return " | ".join(_type_name(a) for a in get_args(tp))
    return "None" if tp is type(None) else getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, who: str) -> Any:
    """Check ``value`` against a simple annotation (int, float, bool, str, Literal, Optional,
    and tuples of these: ``tuple[float, ...]`` or ``tuple[float, float]``).
    """
    origin = get_origin(tp)
    if origin is tuple:
        return _coerce_tuple(value, tp, who)
    if origin is Literal:
        if value in get_args(tp):
            return value
        raise ParameterError(f"{who} must be one of {', '.join(map(repr, get_args(tp)))}; got {value!r}")
    if origin is Union or (origin is not None and str(origin) == "<class 'types.UnionType'>"):
        errors = []
        for option in get_args(tp):
            try:
                return _coerce(value, option, who)
            except ParameterError as exc:
                errors.append(str(exc))
        raise ParameterError(f"{who} must be {_type_name(tp)}; got {value!r}")
    if tp is type(None):
        if value is None:
            return None
        raise ParameterError(f"{who} must be None; got {value!r}")
    if tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
    elif tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if math.isnan(value):
                raise ParameterError(f"{who} must be a number, got NaN")
            return float(value)
    elif tp is str:
        if isinstance(value, str):
            return value
    elif tp is Any:
        return value
    raise ParameterError(f"{who} must be {_type_name(tp)}; got {value!r} ({type(value).__name__})")


def _coerce_tuple(value: Any, tp: Any, who: str) -> tuple[Any, ...]:
    """A sequence of values (a tuple, a list or a 1-D array) as a tuple, each item checked."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__") or getattr(value, "ndim", 1) != 1:
        raise ParameterError(f"{who} must be {_type_name(tp)}; got {value!r} ({type(value).__name__})")
    items = list(value.tolist() if hasattr(value, "tolist") else value)
    args = get_args(tp)
    if len(args) == 2 and args[1] is Ellipsis:
        kinds = [args[0]] * len(items)
    elif len(args) == len(items):
        kinds = list(args)
    else:
        raise ParameterError(f"{who} must be {_type_name(tp)} ({len(args)} items); got {value!r} ({len(items)} items)")
    return tuple(_coerce(item, kind, f"{who}[{i}]") for i, (item, kind) in enumerate(zip(items, kinds, strict=True)))


def _check_range(value: Any, f: dataclasses.Field[Any], who: str) -> None:
    if isinstance(value, tuple):  # a sequence parameter: the range holds for every item
        for i, item in enumerate(value):
            _check_range(item, f, f"{who}[{i}]")
        return
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    if not math.isfinite(value):  # 1e999 is inf: no parameter means anything at infinity
        raise ParameterError(f"{who} = {value!r} is not a finite number")
    low, high = f.metadata.get("low"), f.metadata.get("high")
    lo_open, hi_open = f.metadata.get("low_open"), f.metadata.get("high_open")
    too_low = low is not None and (value <= low if lo_open else value < low)
    too_high = high is not None and (value >= high if hi_open else value > high)
    if too_low or too_high:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_txt = "-inf" if low is None else repr(low)
        hi_txt = "inf" if high is None else repr(high)
        raise ParameterError(f"{who} = {value!r} is outside {left}{lo_txt}, {hi_txt}{right}")
