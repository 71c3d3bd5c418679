"""The study model: validated studies and suites, their entries, the file format's keys and limits.

:mod:`optframe.studies.study` loads them from TOML (the format is documented there).
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from optframe.errors import OptframeError

from .table_spec import ReportSpec

TOP_KEYS = (
    "name",
    "description",
    "seed",
    "repetitions",
    "targets",
    "plugins",
    "start",
    "start_points",
    "success_atol",
    "nonfinite",
    "stopping",
    "algorithms",
    "problems",
    "report",
)
SUITE_KEYS = ("name", "description", "include", "report")
ENTRY_KEYS = ("label", "spec", "stopping", "tags", "grid", "x0", "problems", "suite")
SUITE_KEYS_ENTRY = ("name", "functions", "dimensions", "instances")
#: COCO's function groups of the suites that have them (Hansen et al. 2009, BBOB noiseless
#: functions definitions): a suite entry tags each run with its function's group.
SUITE_GROUPS = {
    "bbob": (
        (1, 5, "separable"),
        (6, 9, "moderate"),
        (10, 14, "ill-conditioned"),
        (15, 19, "multimodal"),
        (20, 24, "weakly-structured"),
    )
}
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
