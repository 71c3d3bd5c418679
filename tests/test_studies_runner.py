"""The study runner: executors agree bit for bit, failures are data, SIGKILL-safe resume (issue 6)."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from optframe.studies import StudyChangedError, load_study, report, run_study
from optframe.studies.cli import register

import _study_problems as sp


@pytest.fixture(autouse=True)
def _no_test_plugins_left():
    """The test plugins (one of them ends its process) must not stay registered for other tests."""
    yield
    sp.unregister()


FAILING = """
[[algorithms]]
label = "rs"
spec = "random_search(batch=20)"

[[algorithms]]
label = "buggy"
spec = "studytest_fail(after=7)"
"""


def study_file(tmp_path, text=None, name="study.toml"):
    path = tmp_path / name
    path.write_text(text or sp.study_text(extra='start = "uniform"'))
    return path


def count(store) -> int:
    db = sqlite3.connect(str(store))
    try:
        return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # the table is not created yet
        return 0
    finally:
        db.close()


# ---------------------------------------------------------------------- executors
@pytest.mark.parametrize(
    "executors",
    [
        (("serial", 1), ("process", 2)),  # and Dask through a scheduler's address, below
        # a local Dask cluster of worker processes (its start-up is most of this test's time)
        pytest.param((("serial", 1), ("process", 2), ("process", 1), ("dask", 2)), marks=pytest.mark.slow),
    ],
)
def test_serial_processes_and_dask_give_identical_stores(tmp_path, executors):
    pytest.importorskip("distributed")
    study = load_study(study_file(tmp_path))
    stores = {}
    for executor, workers in executors:
        store = tmp_path / f"{executor}-{workers}.sqlite"
        outcome = run_study(study, executor=executor, workers=workers, store=store, progress=False)
        assert (outcome.done, outcome.failed, outcome.skipped) == (study.n_runs, 0, 0)
        stores[executor, workers] = sp.snapshot(store)
    # a scheduler given by address (here a threaded cluster on loopback TCP, started by the test)
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1", protocol="tcp", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        run_study(
            study, executor="dask", address=cluster.scheduler_address, store=tmp_path / "addr.sqlite", progress=False
        )
    stores["dask", "address"] = sp.snapshot(tmp_path / "addr.sqlite")
    reference = stores["serial", 1]
    assert len(reference[0]) == study.n_runs and len(reference[1]) > study.n_runs
    for key, snap in stores.items():
        assert snap == reference, f"{key} differs from the serial run"


def test_a_run_stores_everything_it_promises(tmp_path):
    study = load_study(study_file(tmp_path))
    store = tmp_path / "s.sqlite"
    run_study(study, executor="serial", store=store, progress=False)
    rows, traces = sp.snapshot(store)
    row = next(r for r in rows if (r["algorithm"], r["problem"], r["repetition"]) == ("rs b=5", "sphere3", 1))
    assert row["algorithm_spec"] == "random_search(batch=5)" and row["problem_spec"] == "studytest:sphere(n=3)"
    assert json.loads(row["seed_key"]) == ["tiny", "rs b=5", "sphere3", 1] and row["seed"] == 11
    assert len(json.loads(row["x"])) == 3 and len(json.loads(row["x0"])) == 3
    assert row["nfev"] == 300 and row["njev"] == 0 and row["nit"] >= 59 and row["stop_reason"] == "budget"
    assert row["f_star"] == 0.0 and row["fun"] >= 0 and row["error_type"] is None
    assert row["stages"][0]["spec"] == "random_search(batch=5)" and row["stages"][0]["nfev"] == 300
    extra = json.loads(row["extra"])  # the problem's run_metrics(x)
    assert set(extra) == {"distance", "n"} and extra["n"] == 3
    assert json.loads(row["tags"]) == {"b": 5} and json.loads(row["stopping"]) == {"max_evals": 300}
    mine = [t for t in traces if t[1:4] == ("rs b=5", "sphere3", 1)]
    assert mine[-1][6] == row["fun"] and [t[4] for t in mine] == list(range(len(mine)))


def test_a_failing_algorithm_is_recorded_and_reported(tmp_path):
    path = study_file(tmp_path, sp.study_text(algorithms=FAILING))
    store = tmp_path / "f.sqlite"
    outcome = run_study(path, executor="process", workers=2, store=store, progress=False)
    assert outcome.done == 8 and outcome.failed == 4
    rows, _ = sp.snapshot(store)
    bad = [r for r in rows if r["algorithm"] == "buggy"]
    assert len(bad) == 4
    assert all(r["error_type"] == "RuntimeError" and r["error_message"] == "boom after 7 evaluations" for r in bad)
    assert all(r["error_type"] is None for r in rows if r["algorithm"] == "rs")
    rep = report(store)
    assert rep.table.loc[("tiny", "sphere2", "buggy"), "failed"] == 2
    text = rep.to_markdown()
    assert "Failed runs (4)" in text and "boom after 7 evaluations" in text
    # running again skips every stored run, failed ones included, unless asked to retry them
    assert run_study(path, executor="serial", store=store, progress=False).done == 0
    again = run_study(path, executor="serial", store=store, retry_failed=True, progress=False)
    assert (again.done, again.failed) == (4, 4)
    assert sp.snapshot(store) == (rows, sp.snapshot(store)[1])


def test_a_worker_that_dies_is_recorded_and_the_study_finishes(tmp_path):
    algos = FAILING.replace("studytest_fail(after=7)", "studytest_crash")
    path = study_file(tmp_path, sp.study_text(algorithms=algos, repetitions=1))
    store = tmp_path / "c.sqlite"
    outcome = run_study(path, executor="process", workers=2, store=store, progress=False)
    assert outcome.done == 4 and outcome.failed == 2
    rows, _ = sp.snapshot(store)
    assert sorted(r["error_type"] or "-" for r in rows) == ["-", "-", "WorkerCrashed", "WorkerCrashed"]
    assert {r["algorithm"] for r in rows if r["error_type"]} == {"buggy"}


# ---------------------------------------------------------------------- resume
def test_resume_skips_finished_runs(tmp_path):
    path = study_file(tmp_path)
    store = tmp_path / "r.sqlite"
    first = run_study(path, executor="serial", store=store, progress=False)
    second = run_study(path, executor="process", workers=2, store=store, progress=False)
    assert (first.done, second.done, second.skipped) == (12, 0, 12)


def test_a_resumed_suite_runs_nothing_in_any_part(tmp_path):
    # Each part's pending tasks are filtered by that part's own stored runs (a generator built
    # in the loop once read the last part's set, and re-ran every earlier part on resume).
    study_file(tmp_path, sp.study_text(name="one", repetitions=1), name="one.toml")
    other = '\n[[problems]]\nlabel = "sphere4"\nspec = "studytest:sphere(n=4)"\n'  # not one of part one's
    study_file(tmp_path, sp.study_text(name="two", repetitions=1, problems=other), name="two.toml")
    path = study_file(tmp_path, 'name = "both"\ninclude = ["one.toml", "two.toml"]\n', name="both.toml")
    store = tmp_path / "s.sqlite"
    first = run_study(path, executor="serial", store=store, progress=False)
    second = run_study(path, executor="serial", store=store, progress=False)
    assert (first.done, second.done, second.skipped) == (9, 0, 9)


def test_a_changed_study_is_refused_unless_fresh(tmp_path):
    path = study_file(tmp_path)
    store = tmp_path / "c.sqlite"
    run_study(path, executor="serial", store=store, progress=False)
    before = sp.snapshot(store)
    path.write_text(sp.study_text(extra='start = "uniform"', repetitions=3))
    with pytest.raises(StudyChangedError, match=r"different version of study 'tiny' \(changed: repetitions\).*--fresh"):
        run_study(path, executor="serial", store=store, progress=False)
    assert sp.snapshot(store) == before
    # comments and formatting are not changes
    path.write_text("# note\n" + sp.study_text(extra='start = "uniform"'))
    assert run_study(path, executor="serial", store=store, progress=False).done == 0
    path.write_text(sp.study_text(extra='start = "uniform"', repetitions=3))
    fresh = run_study(path, executor="serial", store=store, fresh=True, progress=False)
    assert fresh.done == 18 and count(store) == 18


def _cli(path, store, *extra):
    return [sys.executable, "-m", "optframe.studies", "run", str(path), "--store", str(store), "--no-progress", *extra]


def _kill_when(proc, store, at_least, timeout=60.0):
    deadline = time.monotonic() + timeout
    while count(store) < at_least:
        assert proc.poll() is None, "the study finished before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the process group we started: the runner and its workers
    proc.wait()


@pytest.mark.parametrize(
    "executor, kills",
    [
        ("serial", (3,)),
        ("process", (3,)),
        # killed twice, at different points (resuming a resumed store): the slow run
        pytest.param("serial", (3, 12), marks=pytest.mark.slow),
        pytest.param("process", (3, 12), marks=pytest.mark.slow),
    ],
)
def test_sigkill_part_way_then_resume_equals_an_uninterrupted_run(tmp_path, executor, kills):
    problems = """
[[problems]]
label = "slow"
spec = "studytest:slow(n=2, delay=0.002)"
"""
    text = sp.study_text(repetitions=8, problems=problems, stopping="max_evals = 100")
    path = study_file(tmp_path, text)
    n_runs = 3 * 8
    reference = tmp_path / "reference.sqlite"
    run_study(path, executor="serial", store=reference, progress=False)
    store = tmp_path / "killed.sqlite"
    for at_least in kills:
        proc = subprocess.Popen(
            _cli(path, store, "--executor", executor, "--workers", "2"),
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        _kill_when(proc, store, at_least)
        assert proc.returncode == -signal.SIGKILL
        assert at_least <= count(store) < n_runs
    done = subprocess.run(_cli(path, store, "--executor", executor, "--workers", "2"), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"{n_runs} runs" in done.stderr and "already stored" in done.stderr
    assert sp.snapshot(store) == sp.snapshot(reference)
    db = sqlite3.connect(str(store))
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    db.close()


# ---------------------------------------------------------------------- command line
def _parser():
    parser = argparse.ArgumentParser(prog="optframe")
    register(parser.add_subparsers(dest="command"))
    return parser


def test_cli_run_report_list_check(tmp_path, capsys):
    path = study_file(tmp_path, sp.study_text(algorithms=FAILING))
    store = tmp_path / "cli.sqlite"
    parser = _parser()
    args = parser.parse_args(["study", "check", str(path)])
    assert args.func(args) == 0 and "is valid" in capsys.readouterr().out
    args = parser.parse_args(["study", "run", str(path), "--executor", "serial", "--store", str(store), "--report"])
    assert args.func(args) == 3  # runs failed: the documented exit code (issue 14 item 12)
    out = capsys.readouterr()
    assert "8 runs, 8 run now" in out.err and "## Study `tiny`" in out.out and "Failed runs (4)" in out.out
    args = parser.parse_args(["study", "report", str(store), "--format", "csv"])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("study,problem,algorithm,runs,failed,success,succ 0.1,succ 0.01,ERT 0.1")
    assert len(lines) == 1 + 4
    args = parser.parse_args(["study", "report", str(path), "--store", str(store), "--format", "latex"])
    assert args.func(args) == 0 and "\\toprule" in capsys.readouterr().out
    args = parser.parse_args(["study", "list", str(store), "--runs"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "tiny: 8/8 runs (complete), 4 failed" in out and "sphere2 / buggy: 2 runs, 2 failed" in out


def test_cli_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(sp.study_text().replace("repetitions = 2", "repetitons = 2"))
    proc = subprocess.run(
        [sys.executable, "-m", "optframe.studies", "run", str(bad), "--store", str(tmp_path / "x.sqlite")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"optframe: error: {bad}: repetitons: unknown key 'repetitons'")
    assert not (tmp_path / "x.sqlite").exists()
    proc = subprocess.run(
        [sys.executable, "-m", "optframe.studies", "report", str(tmp_path / "none.sqlite")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "no study store at" in proc.stderr


def test_the_optframe_command_has_the_study_subcommand(tmp_path, capsys):
    cli = pytest.importorskip("optframe.cli")
    path = study_file(tmp_path)
    assert cli.main(["study", "check", str(path)]) == 0
    assert "12 runs" in capsys.readouterr().out


def test_progress_bar_counts_done_and_failed_runs(tmp_path, capsys):
    path = study_file(tmp_path, sp.study_text(algorithms=FAILING, repetitions=1))
    run_study(path, executor="serial", store=tmp_path / "p.sqlite", progress=True)
    err = capsys.readouterr().err
    assert "4/4" in err and "failed=2" in err
    run_study(path, executor="serial", store=tmp_path / "q.sqlite")  # stderr is not a terminal here: no bar
    assert capsys.readouterr().err == ""


def test_missing_optional_dependencies_give_clear_errors(tmp_path, monkeypatch):
    from optframe.studies import RunnerError
    from optframe.studies.reports import ReportError

    path = study_file(tmp_path)
    store = tmp_path / "m.sqlite"
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if dask[distributed] were not installed
    with pytest.raises(RunnerError, match=r"pip install 'optframe\[dask\]'"):
        run_study(path, executor="dask", store=store, progress=False)
    assert not store.exists()  # refused before anything was written
    with pytest.raises(RunnerError, match="unknown executor 'threads'"):
        run_study(path, executor="threads", store=store, progress=False)
    run_study(path, executor="serial", store=store, progress=False)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    monkeypatch.setitem(sys.modules, "matplotlib.backends.backend_agg", None)
    with pytest.raises(ReportError, match=r"pip install 'optframe\[plot\]'"):
        report(store, plots=tmp_path / "plots")
