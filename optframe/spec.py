"""Spec strings: ``em(m=10, max_iter=30)>mdfp(step=0.5)`` describes a configured chain.

Grammar::

    chain   := item ('>' item)*
    item    := unit [ '*' [ '(' key=value (',' key=value)* ')' ] ]
    unit    := stage | '(' chain ')'
    stage   := name [ '(' key=value (',' key=value)* ')' ]
    name    := letters, digits, '_', '-', '.', ':' (starting with a letter or '_')
    value   := a Python literal (number, 'string', True, False, None, tuple, list) or a bare word
               (taken as a string)

A ``*`` after a stage or a parenthesised group repeats it (restarts): ``(em>bfgs)*`` runs
``em>bfgs`` again and again until the run's budget, target or time limit ends it, and
``cma*(grow=2)`` doubles the population at every restart. The options in ``*(...)`` are those
of :class:`optframe.restart.RestartParams`. Parentheses without ``*`` only group.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from .errors import SpecError

_NAME = re.compile(r"[A-Za-z_][\w.\-:]*\Z")


@dataclass(frozen=True)
class StageSpec:
    name: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        if not self.kwargs:
            return self.name
        return f"{self.name}({', '.join(f'{k}={v!r}' for k, v in self.kwargs.items())})"


@dataclass(frozen=True)
class RepeatSpec:
    """A repeated item: ``body`` (a chain of items) run again and again with ``options``."""

    body: list[StageSpec | RepeatSpec]
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def kwargs(self) -> dict[str, Any]:  # (readers that scan stage parameters see the options)
        return self.options

    def __str__(self) -> str:
        body = ">".join(map(str, self.body))
        unit = body if len(self.body) == 1 and isinstance(self.body[0], StageSpec) else f"({body})"
        if not self.options:
            return f"{unit}*"
        return f"{unit}*({', '.join(f'{k}={v!r}' for k, v in self.options.items())})"


ItemSpec = StageSpec | RepeatSpec


def _unquoted(text: str) -> Iterator[tuple[int, str, int]]:
    """``(index, character, bracket depth after it)`` for every character outside quotes; an
    unterminated string is an error once the text is read.
    """
    depth, quote = 0, ""
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        else:
            depth += (ch in "([") - (ch in ")]")
            yield i, ch, depth
    if quote:
        raise SpecError(f"unterminated string in {text!r}")


def split_top_level(text: str, sep: str) -> list[str]:
    """Split ``text`` at ``sep`` outside parentheses, brackets and quotes."""
    parts: list[str] = []
    start = depth = 0
    for i, ch, depth in _unquoted(text):
        if depth < 0:
            raise SpecError(f"unbalanced ')' at position {i} in {text!r}")
        if ch == sep and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    if depth:
        raise SpecError(f"unbalanced '(' in {text!r}")
    parts.append(text[start:])
    return parts


def parse_stage(text: str, whole: str | None = None) -> StageSpec:
    """Parse one ``name(key=value, ...)``."""
    whole = whole if whole is not None else text
    stage = text.strip()
    if not stage:
        raise SpecError(f"empty stage in spec {whole!r}")
    paren = stage.find("(")
    name = (stage if paren < 0 else stage[:paren]).strip()
    if not _NAME.match(name):
        raise SpecError(f"bad name {name!r} in spec {whole!r} (names use letters, digits, '_', '-', '.', ':')")
    if paren < 0:
        return StageSpec(name)
    if not stage.endswith(")"):
        raise SpecError(f"stage {stage!r} in spec {whole!r} must end with ')'")
    return StageSpec(name, _parse_kwargs(stage[paren + 1 : -1], stage, whole))


def parse_chain(text: str, whole: str | None = None) -> list[ItemSpec]:
    """Parse a whole spec into its items: stages, and repeated stages or groups (``*``)."""
    if not isinstance(text, str):
        raise SpecError(f"a spec must be a string, got {type(text).__name__}")
    whole = whole if whole is not None else text
    items: list[ItemSpec] = []
    for part in split_top_level(text, ">"):
        items.extend(_parse_item(part, whole))
    return items


def _parse_item(text: str, whole: str) -> list[ItemSpec]:
    """One item: a stage or ``(chain)``, with an optional ``*`` or ``*(options)`` suffix."""
    pieces = split_top_level(text, "*")
    if len(pieces) > 2:
        raise SpecError(f"more than one '*' in {text.strip()!r} in spec {whole!r} (nest groups instead: '((a>b)*>c)*')")
    unit = pieces[0].strip()
    if unit.startswith("(") and _closing(unit) == len(unit) - 1:
        body = parse_chain(unit[1:-1], whole)
    else:
        body = [parse_stage(unit, whole)]
    if len(pieces) == 1:
        return body  # parentheses without '*' only group
    suffix = pieces[1].strip()
    if suffix and not (suffix.startswith("(") and suffix.endswith(")")):
        raise SpecError(f"'*' in spec {whole!r} must be followed by nothing or '(key=value, ...)', got {suffix!r}")
    options = _parse_kwargs(suffix[1:-1], f"{unit}*{suffix}", whole) if suffix else {}
    return [RepeatSpec(body, options)]


def _closing(text: str) -> int:
    """Index of the parenthesis that closes the one at ``text[0]`` (quotes respected)."""
    for i, ch, depth in _unquoted(text):
        if ch in ")]" and depth == 0:
            return i
    return -1


def _parse_kwargs(args: str, stage: str, whole: str) -> dict[str, Any]:
    if not args.strip():
        return {}
    try:
        call = ast.parse(f"_({args})", mode="eval").body
    except SyntaxError as exc:
        raise SpecError(f"cannot parse the parameters of {stage!r} in spec {whole!r}: {exc.msg}") from None
    if not isinstance(call, ast.Call) or call.args:
        raise SpecError(f"parameters of {stage!r} in spec {whole!r} must be key=value pairs")
    kwargs: dict[str, Any] = {}
    for kw in call.keywords:
        if kw.arg is None:
            raise SpecError(f"'**' is not allowed in {stage!r}")
        if kw.arg in kwargs:
            raise SpecError(f"parameter {kw.arg!r} given twice in {stage!r}")
        kwargs[kw.arg] = _literal(kw.value, kw.arg, stage)
    return kwargs


def _literal(node: ast.AST, key: str, stage: str) -> Any:
    if isinstance(node, ast.Name):
        return node.id
    try:
        return ast.literal_eval(node)
    except ValueError:
        raise SpecError(f"value of {key!r} in {stage!r} is not a literal: {ast.unparse(node)!r}") from None
