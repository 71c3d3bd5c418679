"""Every public name of ``optframe`` (its ``__all__``) has a numpy-style docstring, and the API
reference (docs/api.rst) lists each one.

The rule, for each name:

- a docstring whose first paragraph is a summary (the project writes one- or two-line
  summaries; ruff's pydocstyle checks the formatting of the sections, ``D`` in pyproject.toml);
- a function with parameters (other than ``self``/``cls``) has a ``Parameters`` section naming
  each of them (``*args``/``**kwargs`` as ``*args``/``**kwargs`` or without the stars), and a
  function that returns something (an annotation other than ``None``) has a ``Returns`` (or
  ``Yields``) section;
- a class whose constructor takes arguments documents them in a ``Parameters`` or an
  ``Attributes`` section (a dataclass's fields are its attributes), except exceptions, whose
  argument is their message;
- constants and type aliases need only the summary.

Sections are read by a small parser (a title line underlined with dashes), so the test needs no
Sphinx or numpydoc: the README's test command runs it as is.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from typing import Any

import pytest

import optframe

ROOT = Path(__file__).resolve().parents[1]
NAMES = sorted(optframe.__all__)
_SECTION = re.compile(r"^(\S[^\n]*)\n-{3,}\s*$", re.M)


def sections(doc: str) -> dict[str, str]:
    """``{section title: its text}`` of a numpy-style docstring."""
    found = list(_SECTION.finditer(doc))
    return {
        m.group(1).strip(): doc[m.end() : found[i + 1].start() if i + 1 < len(found) else len(doc)]
        for i, m in enumerate(found)
    }


def documented_names(text: str) -> set[str]:
    """Parameter names listed in a Parameters/Attributes section (``x, y : float`` gives both)."""
    names = set()
    for line in text.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


def _parameters(obj: Any) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


def _returns_something(fn: Any) -> bool:
    ann = inspect.signature(fn).return_annotation
    return ann is not inspect.Signature.empty and ann not in (None, "None", type(None))


def problems(name: str) -> list[str]:
    obj = getattr(optframe, name)
    doc = inspect.getdoc(obj) or ""
    if isinstance(obj, type) and obj.__doc__ is None:
        doc = ""  # inherited from a base class: not this class's own documentation
    out = []
    if not doc.strip() or not doc.strip().splitlines()[0].strip():
        return [f"{name}: no docstring with a summary line"]
    found = sections(doc)
    if inspect.isfunction(obj) or inspect.isbuiltin(obj):
        params = _parameters(obj)
        listed = documented_names(found.get("Parameters", ""))
        missing = [p for p in params if p not in listed]
        if params and "Parameters" not in found:
            out.append(f"{name}: takes {', '.join(params)} but has no Parameters section")
        elif missing:
            out.append(f"{name}: Parameters does not name {', '.join(missing)}")
        if _returns_something(obj) and not ({"Returns", "Yields"} & set(found)):
            out.append(f"{name}: returns a value but has no Returns section")
    elif isinstance(obj, type) and not issubclass(obj, BaseException):
        params = _parameters(obj)
        listed = documented_names(found.get("Parameters", "") + found.get("Attributes", ""))
        if params and not ({"Parameters", "Attributes"} & set(found)):
            out.append(
                f"{name}: its constructor takes {', '.join(params)} but it has no Parameters or Attributes section"
            )
        elif params:
            missing = [p for p in params if p not in listed and p not in ("args", "kwargs")]
            if missing:
                out.append(f"{name}: Parameters/Attributes do not name {', '.join(missing)}")
    return out


#: Names whose modules another branch is rewriting (optframe/chain.py, optframe/evaluator.py): their
#: docstring fixes wait for that merge. Strict: the test fails as soon as they pass, so the list shrinks.
PENDING: set[str] = set()


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            n, marks=pytest.mark.xfail(strict=True, reason="docstring fix pending in a module another branch owns")
        )
        if n in PENDING
        else n
        for n in NAMES
    ],
)
def test_every_public_name_has_a_numpy_style_docstring(name):
    assert problems(name) == []


def test_the_api_reference_lists_every_public_name():
    text = (ROOT / "docs" / "api.rst").read_text(encoding="utf-8")
    block = text.split(".. currentmodule:: optframe.studies")[0]  # the optframe part of the page
    listed = set(re.findall(r"^   (\w+)$", block, re.M))
    assert sorted(set(NAMES) - listed) == []
    assert sorted(listed - set(NAMES)) == []


def test_the_section_parser_reads_numpy_style():
    doc = (
        "Summary.\n\nParameters\n----------\nx, y : float\n    The point.\n**kw\n    Options.\n\n"
        "Returns\n-------\nfloat\n"
    )
    found = sections(doc)
    assert set(found) == {"Parameters", "Returns"}
    assert documented_names(found["Parameters"]) == {"x", "y", "kw"}
