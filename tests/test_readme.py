"""The README stays true: CI runs the README's test command verbatim, and the file map in "How it
fits together" matches the tree."""

from __future__ import annotations

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    head = text.split("\n## ", 1)[0]  # the commands come before the first section
    return re.findall(r"```(?:sh|bash)\n(.+?)\n```", head, flags=re.S)


def test_readme_starts_with_the_two_set_up_commands():
    commands = _readme_commands()
    assert len(commands) == 2, commands
    main_job, tests = commands
    assert "pip install" in main_job and "optframe study run" in main_job
    assert "pip install" in tests and "pytest" in tests


def test_ci_runs_the_readme_test_command_verbatim():
    tests = _readme_commands()[1].strip()
    ci = (ROOT / ".ci" / "run").read_text()
    assert tests in ci, f"{tests!r} is not in .ci/run"


# ------------------------------------------------------------------ the file map
PACKAGES = ("optframe", "algorithms", "problems", "studies", "ik")  # every module under these must be named


def _layout_block() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## How it fits together\n", 1)[1]
    return re.search(r"```\n(.*?)```", section, flags=re.S).group(1)


def layout_names(block: str) -> set[str]:
    """The files the map names, as paths from the root. A line starting in column 0 with
    ``folder/`` opens that folder; every ``name.py`` (or ``.toml``) on it and on the indented
    lines below it is ``folder/name.py``; a file named first on a column-0 line is at the root.
    """
    names: set[str] = set()
    folder = ""
    for line in block.splitlines():
        if line and not line[0].isspace():
            head = line.split()[0]
            folder = head if head.endswith("/") else ""
            if not folder:
                names.add(head)
        names.update(folder + m for m in re.findall(r"(?<![\w./])(\w+\.(?:py|toml))\b", line))
    return names


def package_modules() -> set[str]:
    """Every module of the installed packages (package markers ``__init__.py`` excepted)."""
    return {
        p.relative_to(ROOT).as_posix()
        for d in PACKAGES
        for p in (ROOT / d).rglob("*.py")
        if p.name != "__init__.py" and "__pycache__" not in p.parts
    }


def test_every_file_the_readme_map_names_exists():
    missing = sorted(n for n in layout_names(_layout_block()) if not (ROOT / n).is_file())
    assert not missing, f"README 'How it fits together' names files that do not exist: {missing}"


def test_every_module_is_named_in_the_readme_map():
    unnamed = sorted(package_modules() - layout_names(_layout_block()))
    assert not unnamed, f"modules missing from README 'How it fits together' (add them under their folder): {unnamed}"


def test_the_map_reader_reads_folders_and_root_files():
    block = "pyproject.toml   the package\na/b/     things: x.py\n  y.py   and z.py (not q.pyc)\nc/\n  w.py\n"
    assert layout_names(block) == {"pyproject.toml", "a/b/x.py", "a/b/y.py", "a/b/z.py", "c/w.py"}
