"""The IK wing keeps the shape the kernel keeps (tests/test_code_size.py scans optframe/,
algorithms/, problems/ and studies/; this scans ik/): no module over 450 lines, no function over
60 (``def`` to last line), and no import circle between its modules, lazy imports included
(imports under ``if TYPE_CHECKING`` are annotations only and do not count).
"""

from __future__ import annotations

import ast
from pathlib import Path

IK = Path(__file__).resolve().parents[1] / "ik"
MODULES = sorted(IK.glob("*.py"))


def test_no_module_over_450_lines_and_no_function_over_60():
    long_modules = {p.name: n for p in MODULES if (n := len(p.read_text().splitlines())) > 450}
    long_functions = {}
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = (node.end_lineno or node.lineno) - node.lineno + 1
                if length > 60:
                    long_functions[f"{path.name}::{node.name}"] = length
    assert not long_modules and not long_functions, (long_modules, long_functions)


def _is_type_checking(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"


def imports(tree: ast.AST) -> set[str]:
    """The sibling modules a module imports (``from .x import``, ``from . import x``), at run time."""
    found: set[str] = set()
    for node in ast.iter_child_nodes(tree):
        if _is_type_checking(node):
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            found |= {node.module.split(".")[0]} if node.module else {a.name for a in node.names}
        found |= imports(node)
    return found


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of a graph (each once, from its first module in a depth-first walk)."""
    found, done = [], set()

    def walk(node: str, path: list[str]) -> None:
        for nxt in sorted(graph.get(node, ())):
            if nxt in path:
                found.append(path[path.index(nxt) :] + [nxt])
            elif nxt not in done:
                walk(nxt, path + [nxt])
        done.add(node)

    for start in sorted(graph):
        if start not in done:
            walk(start, [start])
    return found


def test_no_import_circle_in_the_wing():
    graph = {p.stem: imports(ast.parse(p.read_text())) - {p.stem} for p in MODULES}
    assert not cycles(graph), cycles(graph)


def test_the_circle_finder_finds_a_lazy_import_circle():
    lazy = ast.parse("from .b import f\n\ndef g():\n    from .c import h\n")
    guarded = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import A\n")
    assert imports(lazy) == {"b", "c"} and imports(guarded) == set()
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
