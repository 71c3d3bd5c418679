"""Studies: benchmarking experiments declared in TOML files, run anywhere, stored safely, reported.

>>> study = load_study("studies/booth.toml")          # validated: nothing runs on a bad file
>>> run_study(study, executor="process", workers=2)    # resumes: stored runs are skipped
>>> print(report("results/booth.sqlite").to_markdown())

See :mod:`optframe.studies.study` for the file format, :mod:`optframe.studies.store` for the
SQLite layout and `optframe.studies.reports` for the statistics (COCO's ERT, runtime ECDFs).
"""

from typing import Any

from . import _extra  # noqa: F401 (first: a missing [studies] package is named with its pip command)
from .plugins import PluginError, load_plugins
from .runner import RunnerError, RunTask, StudyRun, execute_run, expand, run_study
from .store import Store, StoreError, StudyChangedError
from .study import Entry, Study, StudyError, Suite, load_study, parse_study

__all__ = [
    "Entry",
    "PluginError",
    "Report",
    "RunTask",
    "RunnerError",
    "Store",
    "StoreError",
    "Study",
    "StudyChangedError",
    "StudyError",
    "StudyRun",
    "Suite",
    "execute_run",
    "expand",
    "load_plugins",
    "load_runs",
    "load_study",
    "load_traces",
    "parse_study",
    "report",
    "run_study",
    "summary_table",
]

_REPORT_NAMES = ("Report", "load_runs", "load_traces", "report", "summary_table")


def __getattr__(name: str) -> Any:
    # Reports need pandas; workers, which only run studies, never import it.
    if name in _REPORT_NAMES:
        from . import reports

        return getattr(reports, name)
    raise AttributeError(f"module 'optframe.studies' has no attribute {name!r}")
