"""Study files: a benchmarking experiment declared in TOML and validated before anything runs.

A study file looks like this::

    name = "booth-lambda"            # file-safe: letters, digits, '_', '-', '.'
    description = "Table 2 of the paper"
    seed = 2011                      # every run's stream is SeedSequence(seed, run key)
    repetitions = 30
    targets = [1e-1, 1e-3, 1e-6]     # success tolerances on |f - f*| for the report
    plugins = ["my_plugins.py"]      # modules or files imported first (here and in every worker)
    start = "none"                   # or "uniform": one x0 per (problem, repetition), shared
                                     # by every algorithm (start_points = m draws a population)

    [stopping]                       # max_evals, max_iter, gtol, target, target_gap, max_time
    max_evals = 10_000
    target_gap = 1e-8                # stop once f <= f* + target_gap

    [[algorithms]]
    label = "em-mdfp"
    spec = "em(m=10, max_iter=30)>mdfp"

    [[algorithms]]                   # a grid expands into one entry per combination
    label = "mdfp step={step}"
    spec = "em>mdfp(step={step})"
    grid = { step = [0.1, 0.5, 1.0] }    # grid values also become tags of the runs; a list
                                         # of tables gives points: [{k = 1, tol = 0.1}, ...]

    [[problems]]
    label = "michalewicz-5"
    spec = "hedar:michalewicz(n=5)"
    stopping = { max_evals = 20_000 }    # per-entry overrides (algorithm > problem > study)
    tags = { group = "hedar" }           # free scalars stored with every run
    x0 = [0.5, 0.5, 0.5, 0.5, 0.5]       # problems only: a fixed start point (or population),
                                         # used instead of `start`

A COCO-style suite is one problem entry: ``suite = { name = "bbob", functions = "1-24",
dimensions = [2, 5, 10, 20], instances = "1-5" }`` expands to the 480 problems
``bbob:f{function}(n={n}, instance={instance})`` labelled ``bbob-f{function}-{n}d-i{instance}``
(tags and placeholders ``function``, ``n``, ``instance``, and COCO's function ``group`` for
BBOB); a dimension may be a table with names
of its own, ``{ n = 5, max_evals = 5000 }``, for per-dimension settings.

``algorithms`` and ``problems`` may also be plain spec strings (the label is then the spec).
A string value in ``stopping`` or ``tags`` that is exactly ``"{name}"`` takes the grid value
with its type (``stopping = { target_gap = "{tol}" }``).

Grids: in a table of lists, a list of tables varies its names together while the other lists
vary independently: ``grid = { eps = [{ k = 1, tol = 0.1 }, { k = 2, tol = 0.01 }], t = [1, 2, 3] }``
gives the 6 combinations of a (k, tol) point with a t (the name ``eps`` itself is only a label).

An algorithm entry may run on some problems only: ``problems = ["trid-6"]`` (problem labels;
grid placeholders allowed), e.g. when a paper's protocol differs per problem.

``[report]`` declares the tables ``optframe study run`` prints when it is done and the study's
own tables (fields of runs aggregated per row group), see :mod:`optframe.studies.tables`, and
``summary``, the closing lines with figures computed from the runs, see :mod:`optframe.studies.summary`.

A suite file runs several study files as one::

    name = "paper"
    description = "..."
    include = ["paper/table2.toml", "paper/table3.toml"]   # relative to this file
    [report]
    summary = ["Explained in studies/README.md"]           # optional: plain closing lines

Its studies keep their own names and are stored together in the suite's store
(``results/<suite name>.sqlite``); ``optframe study run|check|report`` take a suite like a study.
``load_study(path, repetitions=N)`` overrides every study's ``repetitions`` (the default store
is then ``results/<name>-r<N>.sqlite``, so the default-sized store is left alone).

Validation collects every mistake (unknown key, wrong type, a spec that does not parse, an
unknown algorithm or problem, a parameter out of range) and raises one :class:`StudyError`
whose lines each name the file, the key and the bad value. Every algorithm chain and problem is
built once during validation.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from optframe.errors import suggest

from .checks import PairChecks
from .grid import EntryChecks
from .model import (
    _NAME,
    DEFAULT_TARGETS,
    ENTRY_KEYS,
    MAX_REPETITIONS,
    MAX_RUNS,
    STOPPING_KEYS,
    SUITE_GROUPS,
    SUITE_KEYS,
    SUITE_KEYS_ENTRY,
    TOP_KEYS,
    Entry,
    Study,
    StudyError,
    Suite,
    study_hash,
)
from .table_spec import parse_report

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib


def load_study(path: str | Path, *, repetitions: int | None = None) -> Study | Suite:
    """Read and validate a study file (every algorithm and problem is built once), or a suite
    file (``include``) with every study it includes.

    ``repetitions`` overrides the file's (every included study's, for a suite).
    """
    return _load(Path(path), repetitions, ())


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StudyError(str(path), [("", "no such study file")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(str(path), [("", f"cannot read the study file: {exc}")]) from None


def _load(path: Path, repetitions: int | None, seen: tuple[Path, ...]) -> Study | Suite:
    return _parse(_read(path), str(path), repetitions, seen + (path.resolve(),))


def parse_study(
    text: str, path: str = "<study>", *, overrides: Mapping[str, Any] | None = None, repetitions: int | None = None
) -> Study | Suite:
    """Validate study TOML ``text``; ``path`` names it in messages and anchors relative plugin paths.

    ``overrides`` replaces top-level keys of the parsed file before validation (tests shrink
    studies this way); ``repetitions`` overrides the repetitions and names the variant's store.
    """
    return _parse(text, path, repetitions, (Path(path).resolve(),), overrides)


def _parse(
    text: str, path: str, repetitions: int | None, seen: tuple[Path, ...], overrides: Mapping[str, Any] | None = None
) -> Study | Suite:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(path, [("", f"invalid TOML: {exc}")]) from None
    data.update(overrides or {})
    variant = ""
    if repetitions is not None:
        if isinstance(repetitions, bool) or not isinstance(repetitions, int) or not 1 <= repetitions <= MAX_REPETITIONS:
            raise StudyError(
                path, [("repetitions", f"override {repetitions!r} must be an integer in [1, {MAX_REPETITIONS}]")]
            )
        variant = f"-r{repetitions}"
    if "include" in data:
        return _suite(path, text, data, repetitions, seen, variant)
    if repetitions is not None:
        data["repetitions"] = repetitions
    study = Validator(path, text, data).study()
    return study if not variant else _with_variant(study, variant)


def _with_variant(study: Study, variant: str) -> Study:
    from dataclasses import replace

    return replace(study, variant=variant)


def _suite(
    path: str, text: str, data: dict[str, Any], repetitions: int | None, seen: tuple[Path, ...], variant: str
) -> Suite:
    errors: list[tuple[str, str]] = []
    for key in data:
        if key not in SUITE_KEYS:
            errors.append(
                (
                    key,
                    suggest(key, SUITE_KEYS, "key") + " (a suite file, with include, holds only "
                    "name, description, include and a report summary; the studies hold the rest)",
                )
            )
    errors.extend(_suite_report(data.get("report")))
    name = data.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        errors.append(("name", f"{name!r} is not a valid suite name (letters, digits, '_', '-', '.')"))
    description = data.get("description", "")
    if not isinstance(description, str):
        errors.append(("description", f"{description!r} must be a string"))
    include = data.get("include")
    studies: list[Study] = []
    if not isinstance(include, list) or not include or not all(isinstance(i, str) and i for i in include):
        errors.append(("include", f"{include!r} must be a non-empty list of study file paths (relative to this file)"))
        include = []
    for i, rel in enumerate(include):
        target = Path(path).parent / rel
        if target.resolve() in seen:
            errors.append((f"include[{i}]", f"{rel!r} includes itself (a cycle of includes)"))
            continue
        try:
            loaded = _load(target, repetitions, seen)
        except StudyError as exc:
            errors.append((f"include[{i}]", str(exc)))
            continue
        studies.extend(loaded.studies)
    names: dict[str, str] = {}
    for s in studies:
        if s.name in names:
            errors.append(
                (
                    "include",
                    f"study name {s.name!r} is used by {names[s.name]} and {s.path}; the studies "
                    "of a suite share a store, so their names must differ",
                )
            )
        names.setdefault(s.name, s.path)
    if errors:
        raise StudyError(path, errors)
    assert isinstance(name, str)  # a bad name is one of the errors above
    return Suite(
        name=name, path=path, text=text, data=data, studies=tuple(studies), description=description, variant=variant
    )


def _suite_report(value: Any) -> list[tuple[str, str]]:
    """A suite's ``[report]``: only ``summary``, plain lines (its studies compute the figures)."""
    if value is None:
        return []
    if not isinstance(value, dict) or set(value) - {"summary"}:
        return [
            ("report", f"{value!r}: a suite's [report] holds only summary = [lines] (the tables belong to its studies)")
        ]
    lines = value.get("summary", [])
    if not isinstance(lines, list) or not all(isinstance(line, str) for line in lines):
        return [("report.summary", f"{lines!r} must be a list of lines (strings)")]
    return [
        (
            f"report.summary[{i}]",
            f"{line!r}: a suite's summary lines are plain text (placeholders belong to its studies' summaries)",
        )
        for i, line in enumerate(lines)
        if "{" in line
    ]


class Validator(EntryChecks, PairChecks):
    """Checks a parsed study; collects every problem instead of stopping at the first."""

    def study(self) -> Study:
        d = self.data
        for key in d:
            if key not in TOP_KEYS:
                self.fail(key, suggest(key, TOP_KEYS, "key"))
        name = self.name(d.get("name"))
        seed = self.integer("seed", d.get("seed", 0), low=0)
        reps = self.integer("repetitions", d.get("repetitions", 1), low=1, high=MAX_REPETITIONS)
        targets = self.targets(d.get("targets", list(DEFAULT_TARGETS)))
        start = self.choice("start", d.get("start", "none"), ("none", "uniform"))
        start_points = self.integer("start_points", d.get("start_points", 1), low=1)
        atol = self.positive("success_atol", d["success_atol"]) if "success_atol" in d else None
        nonfinite = self.choice("nonfinite", d.get("nonfinite", "stop"), ("stop", "inf"))
        description = self.text_value("description", d.get("description", ""))
        stopping = self.stopping("stopping", d.get("stopping", {}))
        plugins = self.plugins(d.get("plugins", []))
        algorithms = self.entries("algorithms", d.get("algorithms"))
        problems = self.entries("problems", d.get("problems"))
        self.check_only(algorithms, problems)
        self.check_size(algorithms, problems, reps)
        report = parse_report(d.get("report"), self.fail)
        f_stars: dict[str, float | None] = {}
        if self.plugins_ok:  # without its plugins, every name they register would be reported unknown
            f_stars = self.build(algorithms, problems, stopping, start)
        self.raise_if_failed()
        return Study(
            name=name,
            path=self.path,
            text=self.text,
            data=d,
            seed=seed,
            repetitions=reps,
            targets=targets,
            stopping=stopping,
            algorithms=algorithms,
            problems=problems,
            plugins=plugins,
            description=description,
            start=start,
            start_points=start_points,
            success_atol=atol,
            nonfinite=nonfinite,
            f_stars=f_stars,
            report=report,
        )


# The model and the checks live in their own modules; their names stay importable from here.
__all__ = [
    "DEFAULT_TARGETS",
    "ENTRY_KEYS",
    "MAX_REPETITIONS",
    "MAX_RUNS",
    "STOPPING_KEYS",
    "SUITE_GROUPS",
    "SUITE_KEYS",
    "SUITE_KEYS_ENTRY",
    "TOP_KEYS",
    "Entry",
    "Study",
    "StudyError",
    "Suite",
    "Validator",
    "load_study",
    "parse_study",
    "study_hash",
    "tomllib",
]
