"""No import circle between the modules of any package: the kernel in its layers, each wing,
each plugin package; lazy imports included (imports under ``if TYPE_CHECKING`` are annotations
only and do not count). Sizes are tests/test_code_size.py's; layers, tests/test_kernel_imports.py's.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("optframe", "studies", "ik", "algorithms", "algorithms/peers", "problems/hedar", "problems/bbob")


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


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_circle_in_the_package(package):
    modules = sorted((ROOT / package).glob("*.py"))
    graph = {p.stem: imports(ast.parse(p.read_text())) - {p.stem} for p in modules}
    assert not cycles(graph), cycles(graph)


def test_the_circle_finder_finds_a_lazy_import_circle():
    lazy = ast.parse("from .b import f\n\ndef g():\n    from .c import h\n")
    guarded = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import A\n")
    assert imports(lazy) == {"b", "c"} and imports(guarded) == set()
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
