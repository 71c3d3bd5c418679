"""Size limits of the code (issue 15's acceptance): no module over 450 lines, no function over
60 lines outside declarative tables.

A function's length runs from its ``def`` line to its last line, docstring and comments
included (decorators excluded). The scope is every Python file of the installed packages: the
kernel ``optframe/``, the plugins ``algorithms/`` and ``problems/``, and the wings ``studies/``
(the study engine, with its scripts) and ``ik/``.

Issue 22's shape: the kernel (``optframe/`` as a folder) at most 5,000 lines, and no top-level
folder more than a third of all the code, so the kernel stays small beside its wings.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 60
MAX_KERNEL_LINES = 5000
FOLDERS = ("optframe", "algorithms", "problems", "studies", "ik")

# Declarative tables: functions whose length is data (one entry a line), not logic. Each entry
# is "path::function" with the reason. Empty today: every long body so far was logic.
DECLARATIVE_TABLES: dict[str, str] = {}

# Front doors whose docstring is their reader's manual page (numpydoc: every parameter, the list
# of methods, examples): counted without the docstring, so that only the code is held to 60 lines.
FRONT_DOORS: dict[str, str] = {
    "optframe/minimize.py::minimize": "the API page of optframe.minimize: its methods and examples",
}

# Modules over the limit on purpose, with the reason. Empty: the evaluator (issue 15 item 7,
# "keeps one module") is one module under the limit, its best-point record a base class in
# optframe/best_record.py and its finite differences in optframe/fdiff.py.
ONE_MODULE_BY_DESIGN: dict[str, str] = {}


def _sources() -> list[Path]:
    files = [p for d in FOLDERS for p in (ROOT / d).rglob("*.py")]
    return sorted(p for p in files if ".venv" not in p.parts and "__pycache__" not in p.parts)


def _lines_by_folder() -> dict[str, int]:
    lines = dict.fromkeys(FOLDERS, 0)
    for path in _sources():
        lines[path.relative_to(ROOT).parts[0]] += len(path.read_text().splitlines())
    return lines


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


@cache
def long_modules() -> dict[str, int]:
    """Every module over the limit -> its line count."""
    counts = {_rel(p): len(p.read_text().splitlines()) for p in _sources()}
    return {name: n for name, n in counts.items() if n > MAX_MODULE_LINES}


@cache
def long_functions() -> dict[str, int]:
    """Every function (or method) over the limit, as "path::qualified.name" -> its length."""
    found: dict[str, int] = {}
    for path in _sources():
        _collect(ast.parse(path.read_text()), _rel(path), "", found)
    return found


def _collect(node: ast.AST, path: str, prefix: str, found: dict[str, int]) -> None:
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            name = prefix + child.name
            if not isinstance(child, ast.ClassDef):
                length = (child.end_lineno or child.lineno) - child.lineno + 1
                if f"{path}::{name}" in FRONT_DOORS:
                    length -= _docstring_lines(child)
                if length > MAX_FUNCTION_LINES:
                    found[f"{path}::{name}"] = length
            _collect(child, path, name + ".", found)
        else:
            _collect(child, path, prefix, found)


def _docstring_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    first = node.body[0]
    is_doc = (
        isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str)
    )
    return (first.end_lineno or first.lineno) - first.lineno + 1 if is_doc else 0


def test_no_module_over_450_lines():
    over = {k: n for k, n in long_modules().items() if k not in ONE_MODULE_BY_DESIGN}
    assert not over, f"modules over {MAX_MODULE_LINES} lines (split them by responsibility): {over}"


def test_no_function_over_60_lines_outside_declarative_tables():
    over = {k: n for k, n in long_functions().items() if k not in DECLARATIVE_TABLES}
    assert not over, f"functions over {MAX_FUNCTION_LINES} lines: {over}"


def test_the_kernel_is_small():
    lines = _lines_by_folder()
    assert lines["optframe"] <= MAX_KERNEL_LINES, f"optframe/ has {lines['optframe']} lines"


def test_no_folder_holds_more_than_a_third_of_the_code():
    lines = _lines_by_folder()
    total = sum(lines.values())
    big = {folder: n for folder, n in lines.items() if n > total / 3}
    assert not big, f"folders over a third of the {total} lines: {big}"


def test_the_allowlists_name_only_real_offenders():
    # A table entry or a pending file that no longer exceeds a limit must leave its list.
    functions, modules = long_functions(), long_modules()
    assert set(DECLARATIVE_TABLES) <= set(functions), "a declarative-table entry is no longer over the limit"
    assert set(ONE_MODULE_BY_DESIGN) <= set(modules), "a module kept whole is within the limit now: drop its entry"
    for key in FRONT_DOORS:  # a front door is listed only while its docstring is what makes it long
        path, name = key.split("::")
        node = next(n for n in ast.walk(ast.parse((ROOT / path).read_text())) if getattr(n, "name", "") == name)
        assert node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES, f"{key} is short now: drop its entry"


def test_the_scan_finds_long_functions_and_methods(tmp_path):
    # The scanner itself can fail: a nested method over the limit is found under its qualified name.
    body = "\n".join(f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    tree = ast.parse(f"class A:\n    def long(self):\n{body}\n    def short(self):\n        pass\n")
    found: dict[str, int] = {}
    _collect(tree, "m.py", "", found)
    assert found == {"m.py::A.long": MAX_FUNCTION_LINES + 1}
