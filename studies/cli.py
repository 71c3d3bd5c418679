"""``optframe study ...``: run, report, list and check studies.

:func:`register` adds the ``study`` command to the ``optframe`` command line (entry point
``optframe.commands``); ``python -m optframe.studies ...`` runs the same commands on their own.
Each handler returns the exit code.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from optframe.cli import run_guarded

#: Exit code of ``study run`` when runs of the study failed (they are stored with their error;
#: ``--retry-failed`` runs them again). 2 is a usage or library error, 130 an interruption.
EXIT_RUNS_FAILED = 3
#: The widest table ``study run`` prints (a wider one goes to a file named in the output).
DEFAULT_WIDTH = 120


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``study`` (with ``run``, ``report``, ``list`` and ``check``) to ``subparsers``."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "study",
        help="run, report and list benchmarking studies (TOML study files)",
        description="Benchmarking studies declared in TOML files.",
    )
    sub = parser.add_subparsers(dest="study_command", metavar="SUBCOMMAND")
    _add_run(sub)
    _add_report(sub)
    _add_list(sub)
    _add_check(sub)
    parser.set_defaults(func=lambda args: _help(parser))
    return parser


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _add_run(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="run a study or a suite of studies (resumes: stored runs are skipped), then "
        "print the tables the study file names in report.print",
        description="Exit codes: 0 every run succeeded as a run; 3 some runs failed (stored with "
        "their error, counted on stderr); 2 an error (one line); 130 interrupted "
        "(Ctrl-C or SIGTERM; stored runs are kept).",
    )
    p.add_argument("file", help="study file (TOML), or a suite file (include = [...])")
    p.add_argument(
        "--executor",
        choices=["serial", "process", "dask"],
        default="process",
        help="where runs execute (default: process)",
    )
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: the number of cores)")
    p.add_argument(
        "--address",
        default=None,
        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: a local cluster on 127.0.0.1)",
    )
    p.add_argument("--store", default=None, help="SQLite store (default: results/<study name>.sqlite)")
    p.add_argument("--fresh", action="store_true", help="discard this study's stored runs and start over")
    p.add_argument("--retry-failed", action="store_true", help="run the stored failed runs again")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="show the progress bar even when stderr is not a terminal",
    )
    bar.add_argument("--no-progress", dest="progress", action="store_false", help="hide the progress bar")
    p.add_argument(
        "--repetitions",
        type=int,
        default=None,
        metavar="N",
        help="override the study's repetitions (every study's, for a suite); the default store is "
        "then results/<name>-r<N>.sqlite",
    )
    tables = p.add_mutually_exclusive_group()
    tables.add_argument("--report", action="store_true", help="print the whole report (markdown) when done")
    tables.add_argument(
        "--no-tables",
        action="store_true",
        help="print no tables when done (default: the tables the study file names in report.print)",
    )
    p.add_argument(
        "--width",
        type=_width,
        default=DEFAULT_WIDTH,
        metavar="COLUMNS",
        help=f"print tables up to this width; wider ones go to markdown files named in the output "
        f"(default: {DEFAULT_WIDTH}; 0: print every table whole)",
    )
    p.set_defaults(func=cmd_run)


def _add_report(sub: Any) -> None:
    p = sub.add_parser("report", help="tables and plots of a study's runs")
    p.add_argument("source", metavar="STORE_OR_FILE", help="a store (.sqlite) or a study file (its default store)")
    p.add_argument("--study", default=None, help="report only this study of the store")
    p.add_argument("--store", default=None, help="store of the study file (default: results/<name>.sqlite)")
    p.add_argument(
        "--format",
        choices=["markdown", "csv", "latex", "parquet"],
        default="markdown",
        help="table format (default: markdown on stdout)",
    )
    p.add_argument("--output", "-o", default=None, help="write the table to this file (required for parquet)")
    p.add_argument("--plots", default=None, metavar="DIR", help="write PNG plots to DIR")
    p.add_argument(
        "--coco",
        default=None,
        metavar="DIR",
        help="write the BBOB runs in COCO's data format, one folder per algorithm (for python -m cocopp DIR/<alg>)",
    )
    p.add_argument(
        "--targets",
        type=_tolerance,
        nargs="+",
        default=None,
        help="success tolerances on |f - f*| (default: the study's targets)",
    )
    p.add_argument(
        "--printed",
        action="store_true",
        help="only the tables the study files name in report.print and the summary (what `study run` "
        "prints, with every table whole)",
    )
    p.set_defaults(func=cmd_report)


def _add_list(sub: Any) -> None:
    p = sub.add_parser("list", help="the studies in a store with their run counts")
    p.add_argument("store", help="a store (.sqlite)")
    p.add_argument("--runs", action="store_true", help="also list runs per (problem, algorithm)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_list)


def _add_check(sub: Any) -> None:
    p = sub.add_parser("check", help="validate a study file (builds every algorithm and problem) without running")
    p.add_argument("file", help="study file (TOML), or a suite file")
    p.add_argument("--repetitions", type=int, default=None, metavar="N", help="as for run")
    p.set_defaults(func=cmd_check)


def _width(text: str) -> int:
    """A table width in columns: 0 (no limit) or at least 40."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of columns") from None
    if value != 0 and value < 40:
        raise argparse.ArgumentTypeError(f"{value} columns is too narrow for a table: give 0 (no limit) or >= 40")
    return value


def _tolerance(text: str) -> float:
    """A success tolerance on |f - f*|: a positive, finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive finite tolerance on |f - f*|, e.g. 1e-6")
    return value


# ---------------------------------------------------------------------- handlers
@contextlib.contextmanager
def _stop_on_sigterm() -> Iterator[None]:
    """SIGTERM (``timeout``, a batch scheduler, ``kill``) stops the run like Ctrl-C: the runner
    terminates its workers, keeps every stored run and exits with 130. A second SIGTERM during
    that cleanup ends the process at once (workers still die with it).
    """
    import signal

    def stop(signum: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread (the command called from a thread): leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def cmd_run(args: argparse.Namespace) -> int:
    from .reports import print_report, report
    from .runner import run_study
    from .study import load_study

    study = load_study(args.file, repetitions=args.repetitions)
    with _stop_on_sigterm():
        outcome = run_study(
            study,
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            store=args.store,
            fresh=args.fresh,
            retry_failed=args.retry_failed,
            progress=args.progress,
        )
    print(outcome, file=sys.stderr)
    code = 0
    if outcome.failed_total:
        print(
            f"optframe: {outcome.failed_total} of {outcome.total} runs failed ({outcome.failed} in this session); "
            f"their errors are in the store and the report; --retry-failed runs them again (exit code "
            f"{EXIT_RUNS_FAILED})",
            file=sys.stderr,
        )
        code = EXIT_RUNS_FAILED
    if args.no_tables:
        return code
    rep = report(args.file, store=outcome.store)
    width = args.width or None
    if args.report:
        print_report(rep)
    else:
        sys.stdout.write(rep.printed_markdown(width))
    summary = rep.summary_text(width)
    if summary:  # the last screen: what was reproduced, what differs and why, where it is explained
        sys.stdout.write("\n" + summary)
    return code


def cmd_report(args: argparse.Namespace) -> int:
    from .reports import print_report, report

    if args.plots is not None and Path(args.plots).exists() and not Path(args.plots).is_dir():
        raise ValueError(f"--plots {args.plots}: exists and is not a folder (plots are written into a folder)")
    rep = report(args.source, study=args.study, store=args.store, targets=args.targets, plots=args.plots)
    if args.printed:
        summary = rep.summary_text()
        text = rep.printed_markdown() + ("\n" + summary if summary else "")
        if args.output:
            Path(args.output).write_text(text, encoding="utf-8")
        else:
            sys.stdout.write(text)
    else:
        print_report(rep, args.format, args.output)
    if args.output:
        print(f"wrote {args.output}", file=sys.stderr)
    for path in rep.plots:
        print(f"wrote {path}", file=sys.stderr)
    if args.coco:
        from .coco import write_coco_from

        folders = write_coco_from(args.source, args.coco, study=args.study, store=args.store)
        for label, folder in folders.items():
            print(f"wrote COCO data of {label!r} to {folder} (python -m cocopp {folder})", file=sys.stderr)
        if not folders:
            print(f"no BBOB runs to write to {args.coco}", file=sys.stderr)
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    from .store import Store

    with Store(args.store, create=False) as db:
        studies = db.studies()
        counts = {s["name"]: _counts(db, s["name"]) for s in studies} if args.runs else {}
    if args.json:
        for s in studies:
            s["runs"] = counts.get(s["name"])
        print(json.dumps(studies, indent=1, default=str))
        return 0
    if not studies:
        print(f"{args.store}: no studies")
    for s in studies:
        state = "complete" if s["done"] >= s["n_runs"] else "incomplete"
        print(
            f"{s['name']}: {s['done']}/{s['n_runs']} runs ({state}), {s['failed']} failed; "
            f"{len(s['algorithms'])} algorithms x {len(s['problems'])} problems; hash {s['hash'][:12]}; "
            f"file {s['path']}"
        )
        for (prob, algo), (n, bad) in counts.get(s["name"], {}).items():
            print(f"    {prob} / {algo}: {n} runs, {bad} failed")
    return 0


def _counts(db: Any, study: str) -> dict[tuple[str, str], tuple[int, int]]:
    rows = db.db.execute(
        "SELECT problem, algorithm, COUNT(*), SUM(error_type IS NOT NULL) FROM runs WHERE study=? "
        "GROUP BY problem, algorithm ORDER BY problem, algorithm",
        (study,),
    ).fetchall()
    return {(p, a): (int(n), int(bad or 0)) for p, a, n, bad in rows}


def cmd_check(args: argparse.Namespace) -> int:
    from .study import Suite, load_study

    study = load_study(args.file, repetitions=args.repetitions)
    if isinstance(study, Suite):
        print(
            f"{args.file}: suite {study.name!r} is valid: {len(study.studies)} studies, {study.n_runs} runs; "
            f"store {study.default_store}"
        )
        for s in study.studies:
            print(f"  {s.path}: study {s.name!r}: {_shape(s)}")
        return 0
    print(f"{args.file}: study {study.name!r} is valid: {_shape(study)}; store {study.default_store}")
    return 0


def _shape(study: Any) -> str:
    pairs = len(study.pairs())
    full = len(study.algorithms) * len(study.problems)
    shape = f"{len(study.algorithms)} algorithms x {len(study.problems)} problems"
    if pairs != full:
        shape += f" ({pairs} pairs)"
    return f"{shape} x {study.repetitions} repetitions = {study.n_runs} runs"


# ---------------------------------------------------------------------- standalone
def main(argv: Sequence[str] | None = None) -> int:
    """``python -m optframe.studies ARGS`` (the same as ``optframe study ARGS``)."""
    parser = argparse.ArgumentParser(prog="optframe")
    sub = parser.add_subparsers(dest="command")
    register(sub)
    args = parser.parse_args(["study", *(sys.argv[1:] if argv is None else argv)])
    return run_guarded(args, "interrupted (stored runs are kept; run again to resume)")
