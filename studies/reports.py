"""Study reports: pandas tables per algorithm x problem, rendered as markdown, CSV, LaTeX or parquet.

Statistics (over the runs that finished without an error; failed runs are counted apart and
listed with their error):

``success``
    fraction of runs the problem's own judge accepted (``Result.success``).
``succ <t>``
    fraction of runs whose best value is within ``t`` of the optimum: ``|f - f*| <= t``.
``ERT <t>``
    expected running time as COCO defines it: the evaluations of all runs, each counted until
    it first reached the target (read from its trace) or until its end, divided by the number
    of runs that reached it; infinite when none did. NaN when ``f*`` is unknown.
``f best/mean/median/std``, ``nfev``, ``njev``, ``time``
    over the runs (means for the counts and the time in seconds).

A study's own tables (its ``[report]`` section, :mod:`optframe.studies.tables`) come first in
the markdown report; :meth:`Report.printed_markdown` renders the tables a study asks
``optframe study run`` to print.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .metrics import ert, first_hits, in_study_order, summary_table
from .store import KEY, ReportError, Store, decode
from .study import DEFAULT_TARGETS
from .tables import BuiltTable, TableSpecError, build_table, parse_report

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

FORMATS = ("markdown", "csv", "latex", "parquet")


# ---------------------------------------------------------------------- loading
def load_runs(store: str | Path | Store, study: str | None = None) -> pd.DataFrame:
    """The ``runs`` table as a DataFrame, JSON columns decoded, ``failed`` added."""
    db = _open(store)
    try:
        names, rows = db.rows(study)
    finally:
        if not isinstance(store, Store):
            db.close()
    df = pd.DataFrame([decode(names, r) for r in rows], columns=names)
    df["failed"] = df["error_type"].notna()
    for col in ("fun", "f_star", "time", "wall_time"):
        df[col] = pd.to_numeric(df[col], errors="coerce").astype(float)
    return df


def load_traces(store: str | Path | Store, study: str | None = None) -> pd.DataFrame:
    """The ``traces`` table: one row per improvement ``(nfev, best_f)`` of each run."""
    db = _open(store)
    try:
        rows = db.trace_rows(study)
    finally:
        if not isinstance(store, Store):
            db.close()
    df = pd.DataFrame(rows, columns=[*KEY, "i", "nfev", "best_f"])
    df["best_f"] = df["best_f"].astype(float)
    return df


def _open(store: str | Path | Store) -> Store:
    return store if isinstance(store, Store) else Store(store, create=False)


# ---------------------------------------------------------------------- statistics
# ---------------------------------------------------------------------- the report
@dataclass
class Report:
    """Tables of one store (all its studies, or one); render with :meth:`render`."""

    store: Path
    table: pd.DataFrame
    errors: pd.DataFrame
    studies: list[dict[str, Any]]
    targets: dict[str, tuple[float, ...]]
    plots: list[Path] = field(default_factory=list)
    custom: dict[str, list[BuiltTable]] = field(default_factory=dict)  # each study's own tables
    printed: dict[str, tuple[str, ...]] = field(default_factory=dict)  # what `study run` prints
    summary: dict[str, list[str]] = field(default_factory=dict)  # each study's summary lines, computed
    closing: list[str] = field(default_factory=list)  # a suite's own summary lines (plain text)
    wide_files: list[Path] = field(default_factory=list)  # tables printed_markdown wrote to files

    def results(self) -> pd.DataFrame:
        cols = ["runs", "failed", "success", "f best", "f mean", "f median", "f std", "nfev", "njev", "time"]
        return self.table[cols]

    def target_table(self, study: str) -> pd.DataFrame:
        t = self.targets[study]
        sub = self.table.xs(study, level="study", drop_level=True) if len(self.table) else self.table
        return sub[[*[f"succ {x:g}" for x in t], *[f"ERT {x:g}" for x in t]]]

    def _has_runs(self, name: str) -> bool:
        return len(self.table) > 0 and name in self.table.index.get_level_values("study")

    def _builtin(self, name: str, table: str) -> str:
        if table == "results":
            res = self.results().xs(name, level="study")
            text: str = res.reset_index().to_markdown(index=False, floatfmt=".4g")
            return "### Results (runs without error)\n\n" + text + "\n"
        targets: str = self.target_table(name).reset_index().to_markdown(index=False, floatfmt=".4g")
        return "### Targets: success rate and ERT (evaluations) for |f - f*| <= t\n\n" + targets + "\n"

    def _heading(self, info: dict[str, Any]) -> list[str]:
        counts = f"{info['done']} of {info['n_runs']} runs stored, {info['failed']} failed"
        return [f"## Study `{info['name']}`\n", f"{counts}; store `{_short(self.store)}`.\n"]

    def printed_markdown(self, width: int | None = None, wide_dir: str | Path | None = None) -> str:
        """The tables each study asks ``optframe study run`` to print (its ``report.print``).

        Parameters
        ----------
        width : int, optional
            The widest table printed, in columns; a wider one is written to a markdown file in
            ``wide_dir`` instead and named in the text (the files are listed in ``wide_files``).
            None prints every table whole.
        wide_dir : str or Path, optional
            Folder for the wide tables (default: ``<store folder>/<store name>-tables``).

        Returns
        -------
        str
            The markdown text.
        """
        out = []
        folder = Path(wide_dir) if wide_dir is not None else self.store.parent / f"{self.store.stem}-tables"
        for info in self.studies:
            name = info["name"]
            wanted = self.printed.get(name, ())
            if not wanted:
                continue
            out.extend(self._heading(info))
            if not self._has_runs(name):
                continue
            custom = {t.spec.name: t for t in self.custom.get(name, [])}
            for table in wanted:
                text = custom[table].to_markdown() if table in custom else self._builtin(name, table)
                out.append(self._fitted(text, name, table, width, folder))
            errs = self.errors[self.errors["study"] == name]
            if len(errs):
                out.append(f"{len(errs)} runs failed; see `optframe study report` for their errors.\n")
        return "\n".join(out).rstrip() + "\n" if out else ""

    def _fitted(self, text: str, study: str, table: str, width: int | None, folder: Path) -> str:
        """``text``, or when a line is wider than ``width`` its heading and the file it went to."""
        widest = max((len(line) for line in text.splitlines()), default=0)
        if width is None or widest <= width:
            return text
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{study}.{table}.md"
        path.write_text(text, encoding="utf-8")
        self.wide_files.append(path)
        heading = text.splitlines()[0]
        if len(heading) > width:
            heading = heading[: width - 3] + "..."
        return f"{heading}\n\n({widest} columns wide, written to {_short(path)})\n"

    def summary_text(self, width: int | None = None) -> str:
        """The closing summary: each study's ``[report] summary`` lines (figures computed from its
        runs) in order, then the suite's own lines; empty when no study has a summary.

        Parameters
        ----------
        width : int, optional
            Lines longer than this are cut with "..." (None: left whole).

        Returns
        -------
        str
            The summary, a heading line first.
        """
        lines = [line for info in self.studies for line in self.summary.get(info["name"], [])] + self.closing
        if not lines:
            return ""
        if width is not None:
            lines = [line if len(line) <= width else line[: width - 3] + "..." for line in lines]
        return "\n".join(["## Summary", "", *lines]) + "\n"

    def to_markdown(self) -> str:
        out = []
        for info in self.studies:
            name = info["name"]
            out.extend(self._heading(info))
            if not self._has_runs(name):
                continue
            for table in self.custom.get(name, []):
                out.append(table.to_markdown())
            out.append(self._builtin(name, "results"))
            out.append(self._builtin(name, "targets"))
            errs = self.errors[self.errors["study"] == name]
            if len(errs):
                out.append(f"### Failed runs ({len(errs)})\n")
                shown = errs.drop(columns=["study"]).head(50)
                out.append(shown.to_markdown(index=False) + "\n")
                if len(errs) > 50:
                    out.append(f"... and {len(errs) - 50} more (see the runs table of the store).\n")
        for p in self.plots:
            out.append(f"![{p.stem}]({p})")
        return "\n".join(out).rstrip() + "\n"

    def flat(self) -> pd.DataFrame:
        return self.table.reset_index()

    def to_csv(self) -> str:
        csv: str = self.flat().to_csv(index=False)
        return csv

    def to_latex(self) -> str:
        from tabulate import tabulate

        parts = []
        for info in self.studies:
            if info["name"] not in self.table.index.get_level_values("study"):
                continue
            sub = self.table.xs(info["name"], level="study").reset_index()
            parts.append(
                f"% study {info['name']}\n"
                + tabulate(sub, headers="keys", tablefmt="latex_booktabs", floatfmt=".4g", showindex=False)
            )
        return "\n\n".join(parts) + "\n"

    def to_parquet(self, path: str | Path) -> Path:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise ReportError("parquet output needs pyarrow: pip install 'optframe[parquet]'") from None
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.flat().to_parquet(path, index=False)
        return path

    def render(self, fmt: str = "markdown", output: str | Path | None = None) -> str | None:
        """The report as text in ``fmt`` (written to ``output`` when given; parquet needs ``output``)."""
        if fmt not in FORMATS:
            raise ReportError(f"unknown report format {fmt!r}; choose one of {', '.join(FORMATS)}")
        if fmt == "parquet":
            if output is None:
                raise ReportError("parquet is a binary format: give an output file (--output PATH)")
            self.to_parquet(output)
            return None
        text = {"markdown": self.to_markdown, "csv": self.to_csv, "latex": self.to_latex}[fmt]()
        if output is not None:
            Path(output).parent.mkdir(parents=True, exist_ok=True)
            Path(output).write_text(text, encoding="utf-8")
            return None
        return text


def report(
    source: str | Path,
    *,
    study: str | None = None,
    targets: Sequence[float] | None = None,
    plots: str | Path | None = None,
    store: str | Path | None = None,
) -> Report:
    """Tables (and PNG plots in the folder ``plots``) of the runs in ``source``: a store, or a
    study file (then its store: ``store`` or ``results/<name>.sqlite``).

    ``study`` picks one study of a store holding several; ``targets`` overrides the tolerances
    stored with each study.
    """
    suite = suite_studies(source)
    store, study = resolve(source, study, store)
    with Store(store, create=False) as db:
        infos = [s for s in db.studies() if study is None or s["name"] == study]
        if study is not None and not infos:
            names = ", ".join(s["name"] for s in db.studies()) or "none"
            raise ReportError(f"{store} holds no study {study!r} (studies: {names})")
        if suite is not None and study is None:  # a suite's studies, in the suite's order
            by_name = {s["name"]: s for s in infos}
            infos = [by_name[n] for n in suite if n in by_name]
        runs, traces = load_runs(db, study), load_traces(db, study)
        per_study = {s["name"]: _targets(db, s["name"], targets) for s in infos}
        current = file_report_sections(source)  # a study file's [report] beats the stored copy
        specs = {s["name"]: _report_spec(db, s["name"], current) for s in infos}
    runs = runs[runs["study"].isin(list(per_study))] if len(runs) else runs
    order = {s["name"]: (s["algorithms"], s["problems"]) for s in infos}
    runs = in_study_order(runs, order) if len(runs) else runs  # tables and plots in the study file's order
    tables = [
        summary_table(runs[runs["study"] == name], traces[traces["study"] == name], t, order)
        for name, t in per_study.items()
    ]
    table = pd.concat(tables) if tables else summary_table(runs, traces, DEFAULT_TARGETS)
    errors = runs.loc[runs["failed"], [*KEY, "error_type", "error_message"]].reset_index(drop=True)
    rep = Report(Path(store), table, errors, infos, per_study)
    for name, spec in specs.items():
        rep.custom[name] = _custom_tables(runs[runs["study"] == name], spec, name)
        rep.printed[name] = spec.printed
        if spec.summary and rep._has_runs(name):
            rep.summary[name] = _summary_lines(runs[runs["study"] == name], spec, rep.custom[name], name)
    if suite is not None and study is None:
        rep.closing = suite_summary(source)
    if plots is not None:
        from .plots import write_plots

        rep.plots = write_plots(runs, traces, per_study, Path(plots))
    return rep


def _short(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it (what a user types)."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _summary_lines(runs: pd.DataFrame, spec: Any, tables: list[BuiltTable], name: str) -> list[str]:
    from .summary import render_summary

    try:
        return render_summary(spec.summary, runs, {t.spec.name: t for t in tables})
    except TableSpecError as exc:
        raise ReportError(f"study {name!r}, summary: {exc}") from None


def suite_summary(source: str | Path) -> list[str]:
    """A suite file's own ``[report] summary`` lines (plain text; empty when it has none)."""
    data = _toml(Path(source)) or {}
    section = data.get("report")
    lines = section.get("summary", []) if isinstance(section, dict) else []
    return [str(line) for line in lines] if isinstance(lines, list) else []


def _report_spec(db: Store, name: str, current: dict[str, Any]) -> Any:
    info = db.study_info(name) or {}
    section = current[name] if name in current else info.get("data", {}).get("report")
    try:
        return parse_report(section)
    except TableSpecError as exc:
        raise ReportError(f"study {name!r}: {exc}") from None


def _toml(path: Path) -> dict[str, Any] | None:
    try:
        data: dict[str, Any] = tomllib.loads(path.read_text(encoding="utf-8"))
        return data
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None


def file_report_sections(source: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """``{study name: its [report] section}`` read from a study or suite file (empty for a store):
    a report edited after the runs needs no new run (the section is not part of the study's hash).
    """
    path = Path(source)
    data = _toml(path) if path.suffix == ".toml" else None
    if data is None or path.resolve() in _seen:
        return {}
    if "include" not in data:
        return {data["name"]: data.get("report")} if isinstance(data.get("name"), str) else {}
    out: dict[str, Any] = {}
    for rel in data.get("include") or []:
        out.update(file_report_sections(path.parent / str(rel), _seen + (path.resolve(),)))
    return out


def _custom_tables(runs: pd.DataFrame, spec: Any, name: str) -> list[BuiltTable]:
    from optframe.registry import make_problem

    out = []
    for t in spec.tables:
        try:
            out.append(build_table(runs, t, make_problem))
        except TableSpecError as exc:
            raise ReportError(f"study {name!r}, table {t.name!r}: {exc}") from None
    return out


def suite_studies(source: str | Path) -> list[str] | None:
    """The study names of a suite file (``include``), in order; None for anything else."""
    path = Path(source)
    data = _toml(path) if path.suffix == ".toml" else None
    if data is None or "include" not in data:
        return None
    return list(file_report_sections(path))


def resolve(
    store_or_file: str | Path, study: str | None = None, store: str | Path | None = None
) -> tuple[Path, str | None]:
    """A store path and study name from a store or a study file (whose default store is used)."""
    path = Path(store_or_file)
    if path.suffix == ".toml":
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
            name = data.get("name")
        except FileNotFoundError:
            raise ReportError(f"{path}: no such study file") from None
        except tomllib.TOMLDecodeError as exc:
            raise ReportError(f"{path}: invalid TOML: {exc}") from None
        if not isinstance(name, str):
            raise ReportError(f"{path}: the study file has no name")
        default = Path("results") / f"{name}.sqlite"
        if "include" in data:  # a suite: its studies share its store
            return Path(store) if store else default, study
        return Path(store) if store else default, study or name
    return path, study


def _targets(db: Store, name: str, override: Sequence[float] | None) -> tuple[float, ...]:
    if override:
        return tuple(float(t) for t in override)
    info = db.study_info(name)
    value = (info or {}).get("data", {}).get("targets", DEFAULT_TARGETS)
    return tuple(float(t) for t in value)


def print_report(rep: Report, fmt: str = "markdown", output: str | Path | None = None) -> None:
    text = rep.render(fmt, output)
    if text is not None:
        sys.stdout.write(text)


__all__ = [
    "FORMATS",
    "Report",
    "ReportError",
    "ert",
    "first_hits",
    "load_runs",
    "load_traces",
    "report",
    "resolve",
    "summary_table",
]
