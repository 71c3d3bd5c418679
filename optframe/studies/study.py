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
own tables (fields of runs aggregated per row group); see :mod:`optframe.studies.tables`.

A suite file runs several study files as one::

    name = "paper"
    description = "..."
    include = ["paper/table2.toml", "paper/table3.toml"]   # relative to this file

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

import hashlib
import itertools
import json
import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import OptframeError, suggest
from .plugins import PluginError, load_plugins, resolve_plugins
from .tables import ReportSpec, parse_report

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

TOP_KEYS = ("name", "description", "seed", "repetitions", "targets", "plugins", "start", "start_points",
            "success_atol", "nonfinite", "stopping", "algorithms", "problems", "report")
SUITE_KEYS = ("name", "description", "include")
ENTRY_KEYS = ("label", "spec", "stopping", "tags", "grid", "x0", "problems", "suite")
SUITE_KEYS_ENTRY = ("name", "functions", "dimensions", "instances")
#: COCO's function groups of the suites that have them (Hansen et al. 2009, BBOB noiseless
#: functions definitions): a suite entry tags each run with its function's group.
SUITE_GROUPS = {"bbob": ((1, 5, "separable"), (6, 9, "moderate"), (10, 14, "ill-conditioned"),
                         (15, 19, "multimodal"), (20, 24, "weakly-structured"))}
STOPPING_KEYS = ("max_evals", "max_iter", "gtol", "target", "target_gap", "max_time")
DEFAULT_TARGETS = (1e-1, 1e-3, 1e-6)
#: Size limits: far above any real study, far below what exhausts a machine (a study's runs are
#: expanded lazily, but the store and the reports hold one row per run).
MAX_REPETITIONS = 100_000
MAX_RUNS = 10_000_000
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]*\Z")


class StudyError(OptframeError, ValueError):
    """A study file that cannot be run; ``problems`` lists every ``(key, message)`` found."""

    def __init__(self, path: str, problems: Sequence[tuple[str, str]]):
        self.path = path
        self.problems = list(problems)
        lines = [f"{path}: {key}: {msg}" if key else f"{path}: {msg}" for key, msg in self.problems]
        head = "" if len(lines) == 1 else f"{path}: {len(lines)} problems in the study file:\n  "
        super().__init__(head + "\n  ".join(lines))


@dataclass(frozen=True)
class Entry:
    """One algorithm or problem of a study, after grid expansion."""

    label: str
    spec: str
    stopping: dict[str, Any] = field(default_factory=dict)
    tags: dict[str, Any] = field(default_factory=dict)
    key: str = ""  # where it came from, e.g. "algorithms[2]" (for messages)
    x0: tuple[Any, ...] | None = None  # problems only: a fixed start point or population
    only: tuple[str, ...] | None = None  # algorithms only: the problem labels it runs on (None: all)

    def runs_on(self, problem: Entry) -> bool:
        return self.only is None or problem.label in self.only


@dataclass(frozen=True)
class Study:
    """A validated study. Build one with :func:`load_study` or :func:`parse_study`."""

    name: str
    path: str
    text: str
    data: dict[str, Any]
    seed: int
    repetitions: int
    targets: tuple[float, ...]
    stopping: dict[str, Any]
    algorithms: tuple[Entry, ...]
    problems: tuple[Entry, ...]
    plugins: tuple[str, ...] = ()
    description: str = ""
    start: str = "none"
    start_points: int = 1
    success_atol: float | None = None
    nonfinite: str = "stop"
    f_stars: dict[str, float | None] = field(default_factory=dict)
    report: ReportSpec = field(default_factory=ReportSpec)
    variant: str = ""  # "-r<N>" when the repetitions were overridden (names the default store)

    @property
    def hash(self) -> str:
        """Hash of the study's content (formatting, comments and the ``[report]`` section, which
        changes no run, do not count).
        """
        return study_hash({k: v for k, v in self.data.items() if k != "report"})

    @property
    def studies(self) -> tuple[Study, ...]:
        """The studies to run: this one (a :class:`Suite` has several)."""
        return (self,)

    def pairs(self) -> list[tuple[Entry, Entry]]:
        """Every (algorithm, problem) pair that runs, problem-major."""
        return [(a, p) for p in self.problems for a in self.algorithms if a.runs_on(p)]

    @property
    def n_runs(self) -> int:
        return len(self.pairs()) * self.repetitions

    @property
    def default_store(self) -> Path:
        return Path("results") / f"{self.name}{self.variant}.sqlite"

    def stopping_for(self, algorithm: Entry, problem: Entry) -> dict[str, Any]:
        """Effective stopping rules: the algorithm's override beats the problem's, which beats the study's."""
        return {**self.stopping, **problem.stopping, **algorithm.stopping}

    def runs(self) -> list[Any]:
        """Every run of the study as a picklable :class:`~optframe.studies.runner.RunTask`."""
        from .runner import expand

        return expand(self)


@dataclass(frozen=True)
class Suite:
    """Several study files run as one (a file with ``include``); its studies keep their names."""

    name: str
    path: str
    text: str
    data: dict[str, Any]
    studies: tuple[Study, ...]
    description: str = ""
    variant: str = ""

    @property
    def hash(self) -> str:
        return study_hash({"suite": self.data, "studies": [s.hash for s in self.studies]})

    @property
    def n_runs(self) -> int:
        return sum(s.n_runs for s in self.studies)

    @property
    def plugins(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(p for s in self.studies for p in s.plugins))

    @property
    def default_store(self) -> Path:
        return Path("results") / f"{self.name}{self.variant}.sqlite"


def study_hash(data: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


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


def parse_study(text: str, path: str = "<study>", *, overrides: Mapping[str, Any] | None = None,
                repetitions: int | None = None) -> Study | Suite:
    """Validate study TOML ``text``; ``path`` names it in messages and anchors relative plugin paths.

    ``overrides`` replaces top-level keys of the parsed file before validation (tests shrink
    studies this way); ``repetitions`` overrides the repetitions and names the variant's store.
    """
    return _parse(text, path, repetitions, (Path(path).resolve(),), overrides)


def _parse(text: str, path: str, repetitions: int | None, seen: tuple[Path, ...],
           overrides: Mapping[str, Any] | None = None) -> Study | Suite:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(path, [("", f"invalid TOML: {exc}")]) from None
    data.update(overrides or {})
    variant = ""
    if repetitions is not None:
        if (isinstance(repetitions, bool) or not isinstance(repetitions, int) or not
                1 <= repetitions <= MAX_REPETITIONS):
            raise StudyError(path, [("repetitions", f"override {repetitions!r} must be an integer in "
                                                    f"[1, {MAX_REPETITIONS}]")])
        variant = f"-r{repetitions}"
    if "include" in data:
        return _suite(path, text, data, repetitions, seen, variant)
    if repetitions is not None:
        data["repetitions"] = repetitions
    study = _Validator(path, text, data).study()
    return study if not variant else _with_variant(study, variant)


def _with_variant(study: Study, variant: str) -> Study:
    from dataclasses import replace

    return replace(study, variant=variant)


def _suite(path: str, text: str, data: dict[str, Any], repetitions: int | None, seen: tuple[Path, ...],
           variant: str) -> Suite:
    errors: list[tuple[str, str]] = []
    for key in data:
        if key not in SUITE_KEYS:
            errors.append((key, suggest(key, SUITE_KEYS, "key") + " (a suite file, with include, holds only "
                                "name, description and include; the studies hold the rest)"))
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
        target = (Path(path).parent / rel)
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
            errors.append(("include", f"study name {s.name!r} is used by {names[s.name]} and {s.path}; the studies "
                                      "of a suite share a store, so their names must differ"))
        names.setdefault(s.name, s.path)
    if errors:
        raise StudyError(path, errors)
    assert isinstance(name, str)  # a bad name is one of the errors above
    return Suite(name=name, path=path, text=text, data=data, studies=tuple(studies), description=description,
                 variant=variant)


class _Validator:
    """Checks a parsed study; collects every problem instead of stopping at the first."""

    def __init__(self, path: str, text: str, data: dict[str, Any]):
        self.path, self.text, self.data = path, text, data
        self.errors: list[tuple[str, str]] = []
        self.plugins_ok = True

    def fail(self, key: str, msg: str) -> None:
        if (key, msg) not in self.errors:  # a pair check may find the same fault for every algorithm
            self.errors.append((key, msg))

    def raise_if_failed(self) -> None:
        if self.errors:
            raise StudyError(self.path, self.errors)

    # ------------------------------------------------------------------ top level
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
        return Study(name=name, path=self.path, text=self.text, data=d, seed=seed, repetitions=reps,
                     targets=targets, stopping=stopping, algorithms=algorithms, problems=problems,
                     plugins=plugins, description=description, start=start, start_points=start_points,
                     success_atol=atol, nonfinite=nonfinite, f_stars=f_stars, report=report)

    def check_only(self, algorithms: tuple[Entry, ...], problems: tuple[Entry, ...]) -> None:
        labels = [p.label for p in problems]
        for a in algorithms:
            for name in a.only or ():
                if name not in labels:
                    self.fail(f"{a.key}.problems", suggest(name, labels, "problem label"))
            if a.only is not None and problems and not any(a.runs_on(p) for p in problems):
                self.fail(f"{a.key}.problems", "runs on no problem")

    def check_size(self, algorithms: tuple[Entry, ...], problems: tuple[Entry, ...], reps: int) -> None:
        pairs = sum(a.runs_on(p) for a in algorithms for p in problems)
        if pairs * reps > MAX_RUNS:
            self.fail("repetitions", f"{pairs} pairs x {reps} repetitions = {pairs * reps} runs is more than "
                                     f"{MAX_RUNS}: split the study")

    def name(self, value: Any) -> str:
        if value is None:
            self.fail("name", "missing: every study needs a name (it names the store results/<name>.sqlite)")
        elif not isinstance(value, str) or not _NAME.match(value):
            self.fail("name", f"{value!r} is not a valid study name (letters, digits, '_', '-', '.'; "
                              "it is used in file names)")
        else:
            return value
        return ""

    # ------------------------------------------------------------------ scalars
    def integer(self, key: str, value: Any, low: int, high: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
            self.fail(key, f"{value!r} must be an integer >= {low}" + (f" and <= {high}" if high is not None else ""))
            return low
        return value

    def positive(self, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or math.isinf(value):
            self.fail(key, f"{value!r} must be a positive number")
            return 1.0
        return float(value)

    def choice(self, key: str, value: Any, choices: Sequence[str]) -> str:
        if value not in choices:
            self.fail(key, f"{value!r} must be one of {', '.join(map(repr, choices))}")
            return choices[0]
        return str(value)  # one of the choices

    def text_value(self, key: str, value: Any) -> str:
        if not isinstance(value, str):
            self.fail(key, f"{value!r} must be a string")
            return ""
        return value

    def targets(self, value: Any) -> tuple[float, ...]:
        if not isinstance(value, list) or not value:
            self.fail("targets", f"{value!r} must be a non-empty list of positive tolerances, e.g. [1e-1, 1e-3, 1e-6]")
            return DEFAULT_TARGETS
        out = tuple(self.positive(f"targets[{i}]", v) for i, v in enumerate(value))
        if len(set(out)) != len(out):
            self.fail("targets", f"{value!r} has repeated tolerances")
        return out

    # ------------------------------------------------------------------ tables
    def stopping(self, key: str, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key, f"{value!r} must be a table of stopping rules ({', '.join(STOPPING_KEYS)})")
            return {}
        out: dict[str, Any] = {}
        for k, v in value.items():
            where = f"{key}.{k}"
            if k not in STOPPING_KEYS:
                self.fail(where, suggest(k, STOPPING_KEYS, "stopping rule"))
            elif k in ("max_evals", "max_iter"):
                out[k] = self.integer(where, v, low=1)
            elif k in ("gtol", "max_time"):
                out[k] = self.positive(where, v)
            elif k == "target_gap":
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or math.isinf(v):
                    self.fail(where, f"{v!r} must be a number >= 0 (stop once f <= f* + target_gap)")
                else:
                    out[k] = float(v)
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                self.fail(where, f"{v!r} must be a number (stop once f <= target)")
            else:
                out[k] = float(v)
        if "target" in out and "target_gap" in out:
            self.fail(key, "give target or target_gap, not both")
        return out

    def plugins(self, value: Any) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            self.fail("plugins", f"{value!r} must be a list of module names or .py file paths")
            self.plugins_ok = False
            return ()
        try:
            resolved = resolve_plugins(value, Path(self.path).parent)
            load_plugins(resolved)
        except PluginError as exc:
            self.fail("plugins", str(exc))
            self.plugins_ok = False
            return ()
        return resolved

    def entries(self, key: str, value: Any) -> tuple[Entry, ...]:
        if value is None:
            self.fail(key, f"missing: list the {key}, e.g. {key} = [{{ label = \"...\", spec = \"...\" }}]")
            return ()
        if not isinstance(value, list) or not value:
            self.fail(key, f"{value!r} must be a non-empty list of {{label, spec}} tables or spec strings")
            return ()
        out: list[Entry] = []
        for i, item in enumerate(value):
            out.extend(self.entry(f"{key}[{i}]", item))
        labels: dict[str, str] = {}
        for e in out:
            if e.label in labels:
                self.fail(f"{e.key}.label", f"{e.label!r} is used twice (also by {labels[e.label]}); labels name runs "
                                            "and must be unique")
            labels.setdefault(e.label, e.key)
        return tuple(out)

    def entry(self, key: str, item: Any) -> list[Entry]:
        if isinstance(item, str):
            item = {"spec": item}
        if not isinstance(item, dict):
            self.fail(key, f"{item!r} must be a spec string or a table with label and spec")
            return []
        for k in item:
            if k not in ENTRY_KEYS:
                self.fail(f"{key}.{k}", suggest(k, ENTRY_KEYS, "key"))
        if "suite" in item:
            item = self.suite_entry(key, item)
            if item is None:
                return []
        spec = item.get("spec")
        if not isinstance(spec, str) or not spec.strip():
            self.fail(f"{key}.spec", f"{spec!r}: a non-empty spec string is required")
            return []
        label = item.get("label", spec)
        if not isinstance(label, str) or not label.strip():
            self.fail(f"{key}.label", f"{label!r} must be a non-empty string")
            return []
        tags = item.get("tags", {})
        if not isinstance(tags, dict):
            self.fail(f"{key}.tags", f"{tags!r} must be a table of scalars")
            return []
        stopping = item.get("stopping", {})
        x0 = self.x0(f"{key}.x0", item.get("x0"))
        only = self.only(f"{key}.problems", item.get("problems"))
        grid = self.grid(f"{key}.grid", item.get("grid", {}))
        out = []
        for n, values in enumerate(grid):
            where = key if len(grid) == 1 else f"{key} (grid point {n}: {_show(values)})"
            parts = {"label": label, "spec": spec, "stopping": stopping, "tags": tags, "problems": only}
            expanded = self.substitute(where, parts, values)
            if expanded is None:
                continue
            all_tags = {**values, **expanded["tags"]}
            for t, v in all_tags.items():
                if not isinstance(v, (str, int, float, bool)):
                    self.fail(f"{where}.tags.{t}", f"{v!r} must be a string, number or boolean")
            entry_stopping = self.stopping(f"{where}.stopping", expanded["stopping"])
            out.append(Entry(expanded["label"], expanded["spec"], entry_stopping, all_tags, where, x0,
                             expanded["problems"]))
        return out

    def suite_entry(self, key: str, item: dict[str, Any]) -> dict[str, Any] | None:
        """A COCO-style suite as one problem entry: functions x dimensions x instances.

        ``suite = { name = "bbob", functions = "1-24", dimensions = [2, 5], instances = "1-5" }``
        becomes the grid of ``<name>:f{function}(n={n}, instance={instance})`` problems, labelled
        ``<name>-f{function}-{n}d-i{instance}``, with ``function``, ``n`` and ``instance`` as tags
        (and placeholders; also ``group``, COCO's function group, for the suites in
        :data:`SUITE_GROUPS`). ``functions`` and ``instances`` are lists of integers or ``"a-b"``
        ranges; ``dimensions`` lists integers, or tables with ``n`` and names of their own
        (``{ n = 5, max_evals = 5000 }``) for per-dimension settings such as the budget.
        """
        where = f"{key}.suite"
        suite = item["suite"]
        if not isinstance(suite, dict):
            self.fail(where, f"{suite!r} must be a table, e.g. suite = {{ name = \"bbob\", functions = \"1-24\", "
                             "dimensions = [2, 5], instances = \"1-5\" }")
            return None
        for k in suite:
            if k not in SUITE_KEYS_ENTRY:
                self.fail(f"{where}.{k}", suggest(k, SUITE_KEYS_ENTRY, "key"))
        if "spec" in item or "grid" in item:
            self.fail(where, "a suite entry makes its own spec and grid: remove spec and grid")
            return None
        name = suite.get("name")
        if not isinstance(name, str) or not _NAME.match(name):
            self.fail(f"{where}.name", f"{name!r} must be a problem family name, e.g. \"bbob\"")
            return None
        axes = [self.id_list(f"{where}.{k}", suite.get(k), k[:-1]) for k in ("functions", "instances")]
        dims = self.dimensions(f"{where}.dimensions", suite.get("dimensions"))
        ids, instances = axes
        if ids is None or instances is None or dims is None:
            return None
        functions: list[Any] = ids
        if name in SUITE_GROUPS:  # the group travels with the function, as a tag
            functions = [{"function": f, "group": next((g for a, b, g in SUITE_GROUPS[name] if a <= f <= b), "other")}
                         for f in functions]
        return {**item, "spec": f"{name}:f{{function}}(n={{n}}, instance={{instance}})",
                "label": item.get("label", f"{name}-f{{function}}-{{n}}d-i{{instance}}"),
                "grid": {"function": functions, "n": dims, "instance": instances}}

    def id_list(self, key: str, value: Any, what: str) -> list[int] | None:
        """Positive integers from a list (of integers and ``"a-b"`` ranges) or one range string."""
        items = value if isinstance(value, list) else [value]
        out: list[int] = []
        for v in items:
            m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", v) if isinstance(v, str) else None
            a, b = (int(m.group(1)), int(m.group(2) or m.group(1))) if m else (0, 0)
            if m and 1 <= a <= b:
                out.extend(range(a, b + 1))
            elif isinstance(v, int) and not isinstance(v, bool) and v >= 1:
                out.append(v)
            else:
                self.fail(key, f"{v!r}: each {what} must be a positive integer or a range \"a-b\" (a <= b)")
                return None
        if not out or len(set(out)) != len(out):
            self.fail(key, f"{value!r} must name each {what} once (and at least one)")
            return None
        return out

    def dimensions(self, key: str, value: Any) -> list[Any] | None:
        if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            if all(isinstance(v.get("n"), int) and v["n"] >= 1 for v in value) and len({tuple(v) for v in value}) == 1:
                return [dict(v) for v in value]
        elif isinstance(value, list) and value and all(isinstance(v, int) and not isinstance(v, bool) and v >= 1
                                                        for v in value):
            return [{"n": v} for v in value]
        self.fail(key, f"{value!r} must be a list of dimensions, e.g. [2, 5, 10], or of tables that all set n "
                       "and the same names, e.g. [{ n = 2, max_evals = 2000 }, { n = 5, max_evals = 5000 }]")
        return None

    def only(self, key: str, value: Any) -> tuple[str, ...] | None:
        if value is None:
            return None
        if not key.startswith("algorithms"):
            self.fail(key, "problems belongs to an algorithm entry (the problem labels it runs on)")
            return None
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
            self.fail(key, f"{value!r} must be a non-empty list of problem labels")
            return None
        return tuple(value)

    def x0(self, key: str, value: Any) -> tuple[Any, ...] | None:
        if value is None:
            return None
        if key.startswith("algorithms"):
            self.fail(key, "x0 belongs to a problem entry (every algorithm then starts there)")
            return None
        population = isinstance(value, list) and bool(value) and all(isinstance(v, list) for v in value)
        rows = value if population else [value]
        ok = all(isinstance(r, list) and r and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
                 for r in rows)
        if not ok or len({len(r) for r in rows}) != 1:
            self.fail(key, f"{value!r} must be a point (a list of numbers) or a population (a list of such lists)")
            return None
        if population:
            return tuple(tuple(float(v) for v in r) for r in rows)
        return tuple(float(v) for v in value)

    def grid(self, key: str, value: Any) -> list[dict[str, Any]]:
        """A table of lists gives every combination; a list of tables gives exactly those points."""
        if isinstance(value, list) and value and all(isinstance(v, dict) and v for v in value):
            if len({tuple(v) for v in value}) != 1:
                self.fail(key, "every point of a grid list must set the same names")
            return [dict(v) for v in value]
        if not isinstance(value, dict) or not all(isinstance(v, list) and v for v in value.values()):
            self.fail(key, f"{value!r} must be a table of non-empty lists (every combination), e.g. grid = "
                           "{ step = [0.1, 0.5] }, or a list of tables (those points), e.g. grid = "
                           "[{ k = 1, tol = 0.1 }, { k = 2, tol = 0.01 }]")
            return [{}]
        axes: list[list[dict[str, Any]]] = []
        names: dict[str, str] = {}
        for axis, values in value.items():
            points = self.grid_axis(f"{key}.{axis}", axis, values)
            for name in points[0]:
                if name in names:
                    self.fail(f"{key}.{axis}", f"grid name {name!r} is also set by {names[name]!r}")
                names.setdefault(name, axis)
            axes.append(points)
        return [{k: v for point in combo for k, v in point.items()} for combo in itertools.product(*axes)]

    def grid_axis(self, key: str, axis: str, values: list[Any]) -> list[dict[str, Any]]:
        """One axis of a table grid: plain values of ``axis``, or a list of tables (names varied together)."""
        tables = [isinstance(v, dict) for v in values]
        if not any(tables):
            return [{axis: v} for v in values]
        if not all(tables) or not all(values) or len({tuple(v) for v in values}) != 1:
            self.fail(key, "a list of tables in a grid must hold only non-empty tables that all set the same names")
            return [{}]
        return [dict(v) for v in values]

    def substitute(self, where: str, parts: dict[str, Any], values: dict[str, Any]) -> dict[str, Any] | None:
        """Fill ``{name}`` placeholders with grid values (an exact ``"{name}"`` keeps the value's type)."""
        bad = False

        def fill(text: str, key: str) -> Any:
            nonlocal bad
            if not values:  # no grid: braces are literal (a spec may hold a dict literal)
                return text
            exact = re.fullmatch(r"\{(\w+)\}", text)
            if exact and exact.group(1) in values:
                return values[exact.group(1)]
            try:
                return text.format_map(values)
            except (KeyError, IndexError, ValueError) as exc:
                self.fail(f"{where}.{key}", f"{text!r}: bad placeholder {exc} (grid names: "
                                            f"{', '.join(values) or 'none'}; write {{{{ and }}}} for braces)")
                bad = True
                return None

        out: dict[str, Any] = {}
        for name in ("label", "spec"):
            out[name] = fill(parts[name], name)
        for name in ("stopping", "tags"):
            table = parts[name]
            if not isinstance(table, dict):
                self.fail(f"{where}.{name}", f"{table!r} must be a table")
                return None
            out[name] = {k: fill(v, f"{name}.{k}") if isinstance(v, str) else v for k, v in table.items()}
        only = parts.get("problems")
        out["problems"] = None if only is None else tuple(str(fill(v, "problems")) for v in only)
        if bad:
            return None
        if not isinstance(out["spec"], str) or not isinstance(out["label"], str):
            self.fail(where, "label and spec must stay strings after grid substitution")
            return None
        return out

    # ------------------------------------------------------------------ building
    def build(self, algorithms: tuple[Entry, ...], problems: tuple[Entry, ...], stopping: dict[str, Any],
              start: str) -> dict[str, float | None]:
        """Build every chain and problem once; check the pairs that cannot run together."""
        from ..chain import Chain
        from ..registry import make_problem

        chains = {}
        for a in algorithms:
            try:
                chains[a.label] = Chain.from_spec(a.spec)
            except Exception as exc:  # any plugin error is a study error, reported with its key
                self.fail(f"{a.key}.spec", f"{a.spec!r}: {_why(exc)}")
        built = {}
        for p in problems:
            try:
                built[p.label] = make_problem(p.spec)
            except Exception as exc:
                self.fail(f"{p.key}.spec", f"{p.spec!r}: {_why(exc)}")
        for p in problems:
            if p.x0 is not None and p.label in built:
                self.check_x0(p, built[p.label])
            for a in algorithms:
                if p.label in built and a.label in chains and a.runs_on(p):
                    merged = {**stopping, **p.stopping, **a.stopping}
                    self.check_pair(a, p, chains[a.label], built[p.label], merged, start)
        return {label: problem.f_star for label, problem in built.items()}

    def check_x0(self, p: Entry, problem: Any) -> None:
        from ..algorithm import Start

        try:
            Start.of(p.x0, problem.lower, problem.upper, p.label)
        except ValueError as exc:
            self.fail(f"{p.key}.x0", str(exc))

    def check_pair(self, a: Entry, p: Entry, chain: Any, problem: Any, stopping: dict[str, Any], start: str) -> None:
        if "target_gap" in stopping and problem.f_star is None:
            self.fail(f"{p.key}.spec", f"{p.spec!r} has no known f* (f_star), so stopping.target_gap cannot be used "
                                       "with it; use stopping.target instead")
        if p.x0 is not None:
            return
        first = chain.stages[0]
        if start == "none" and first.needs_finite_bounds and not problem.has_finite_bounds:
            self.fail(f"{a.key}.spec", f"{a.spec!r} starts with {first.name!r}, which needs finite bounds, but problem "
                                       f"{p.label!r} has infinite ones; set start = \"uniform\" or bound the problem")


def _show(values: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in values.items())


def _why(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text if isinstance(exc, OptframeError) else f"{type(exc).__name__}: {text}"
