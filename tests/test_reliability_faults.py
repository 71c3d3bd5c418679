"""Processes, executors and stores under faults (issue 14 items 4 (study sizes), 7-12).

The fault tests run ``optframe study run`` as a real process (``python -m optframe.studies``),
kill it by PID and count what it leaves behind. Before the fixes: SIGKILL or SIGTERM left the
pool's workers, the forkserver and the resource tracker alive for good; Dask with runs that
kill their worker hung or recorded healthy runs as crashed; two runners on one store both ran
everything; a full disk gave a raw sqlite3 traceback; read-only stores could not be reported;
``study run`` exited 0 when runs failed; every task of a study was built in memory up front.
"""

from __future__ import annotations

import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from optframe.studies import StudyError, load_study, run_study

import _study_problems as sp

psutil = pytest.importorskip("psutil")  # comes with dask[distributed] (the [all] extra)

#: The long fault tests (the Dask attempts, about 3 minutes; killing a runner with SIGKILL; a
#: second runner; a full disk) run only when asked (tests/conftest.py), as CI does:
#: ``OPTFRAME_SLOW_TESTS=1 python -m pytest tests/test_reliability_faults.py``. The default run
#: keeps the faults that take a few seconds: SIGTERM to a process runner, runs that fail.
slow = pytest.mark.slow


@pytest.fixture(autouse=True)
def _no_test_plugins_left():
    yield
    sp.unregister()


SLOW = """
[[problems]]
label = "slow"
spec = "studytest:slow(n=2, delay=0.005)"
"""
ONE_ALGORITHM = """
[[algorithms]]
label = "rs"
spec = "random_search(batch=10)"
"""
CRASHING = """
[[algorithms]]
label = "rs"
spec = "random_search(batch=20)"

[[algorithms]]
label = "rs5"
spec = "random_search(batch=5)"

[[algorithms]]
label = "crash"
spec = "studytest_crash"
problems = ["sphere2"]
"""


FAILING = """
[[algorithms]]
label = "rs"
spec = "random_search(batch=20)"

[[algorithms]]
label = "buggy"
spec = "studytest_fail(after=7)"
"""


def _write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _slow_study(tmp_path: Path, repetitions: int = 16) -> Path:
    return _write(tmp_path, sp.study_text("faults", repetitions=repetitions, algorithms=ONE_ALGORITHM, problems=SLOW))


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "optframe.studies", *args]


def _main(capsys, *args: str) -> tuple[int, str, str]:
    """``optframe study ARGS`` in this process (the same code path as the command, faster)."""
    from optframe.studies.cli import main

    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def _start(path: Path, store: Path, *extra: str, log: Path) -> subprocess.Popen:
    # stderr to a file, not a pipe: a leaked worker holding the pipe must not hang the test
    return subprocess.Popen(
        _cmd("run", str(path), "--store", str(store), "--no-progress", *extra),
        stdout=subprocess.DEVNULL,
        stderr=log.open("w"),
        start_new_session=True,
    )


def _count(store: Path) -> int:
    if not store.exists():
        return 0
    db = sqlite3.connect(str(store))
    try:
        return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0
    finally:
        db.close()


def _wait_for(predicate, timeout: float = 60.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _alive(procs: list) -> list:
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def _kill_all(procs: list) -> None:
    """Clean up after a failing test: the processes this test started, by PID."""
    for p in _alive(procs):
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass


# ---------------------------------------------------------------------- item 7: no leaked processes
@pytest.mark.parametrize("executor", ["process", pytest.param("dask", marks=slow)])
@pytest.mark.parametrize(
    "signum", [pytest.param(signal.SIGKILL, marks=slow), signal.SIGTERM], ids=["SIGKILL", "SIGTERM"]
)
def test_killing_the_runner_leaves_no_process_behind(tmp_path, signum, executor):
    if executor == "dask":
        pytest.importorskip("distributed")
    path = _slow_study(tmp_path)
    store, log = tmp_path / "k.sqlite", tmp_path / "err.txt"
    proc = _start(path, store, "--executor", executor, "--workers", "2", log=log)
    descendants: list = []
    try:
        _wait_for(lambda: _count(store) >= 2, what="the first runs")
        descendants = psutil.Process(proc.pid).children(recursive=True)
        assert len(descendants) >= 2  # the workers (and the forkserver, the resource tracker)
        os.kill(proc.pid, signum)  # the runner only, as the OOM killer or a scheduler would
        proc.wait(timeout=30)
        # every worker ends with its runner (the watchdog looks every 0.2 s)
        deadline = time.monotonic() + 10
        while _alive(descendants) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = _alive(descendants)
        assert not left, f"{len(left)} processes outlived the runner: {[p.cmdline()[-1][:60] for p in left]}"
    finally:
        _kill_all([*descendants, psutil.Process(proc.pid)] if proc.poll() is None else descendants)
    err = log.read_text()
    if signum == signal.SIGTERM:  # stopped like Ctrl-C: one line, exit code 130, no traceback
        assert proc.returncode == 130, err
        assert "interrupted (stored runs are kept; run again to resume)" in err and "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    kept = _count(store)
    assert 2 <= kept < 16
    if signum == signal.SIGKILL:
        return  # resuming after SIGKILL: test_sigkill_part_way_then_resume_equals_an_uninterrupted_run
    done = run_study(path, executor="serial", store=store, progress=False)  # resume
    assert (done.skipped, done.done) == (kept, 16 - kept)
    reference = tmp_path / "reference.sqlite"
    run_study(path, executor="serial", store=reference, progress=False)
    assert sp.snapshot(store) == sp.snapshot(reference)


# ---------------------------------------------------------------------- item 8: Dask with crashing runs
def _crash_study(tmp_path: Path, repetitions: int) -> Path:
    return _write(tmp_path, sp.study_text("crashy", repetitions=repetitions, algorithms=CRASHING), "crashy.toml")


def _dask_attempt(path: Path, store: Path, timeout: float) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    try:
        done = subprocess.run(
            _cmd(
                "run",
                str(path),
                "--store",
                str(store),
                "--executor",
                "dask",
                "--workers",
                "2",
                "--no-progress",
                "--no-tables",
            ),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"the Dask run hung (no end after {timeout:.0f} s)")
    return time.perf_counter() - t0, done


def _crashed(store: Path) -> list[tuple]:
    rows, _ = sp.snapshot(store)
    return sorted((r["algorithm"], r["problem"], r["repetition"]) for r in rows if r["error_type"] == "WorkerCrashed")


def _dask_matches_the_process_executor(tmp_path: Path, repetitions: int, attempts: int) -> None:
    pytest.importorskip("distributed")
    path = _crash_study(tmp_path, repetitions)
    reference = tmp_path / "process.sqlite"
    run_study(path, executor="process", workers=2, store=reference, progress=False)
    expected = [("crash", "sphere2", r) for r in range(repetitions)]
    assert _crashed(reference) == expected  # exactly the runs that kill their process
    times = []
    for i in range(attempts):
        store = tmp_path / f"dask{i}.sqlite"
        seconds, done = _dask_attempt(path, store, timeout=240)
        times.append(seconds)
        assert _crashed(store) == expected, done.stderr
        assert sp.snapshot(store) == sp.snapshot(reference)  # the same records as the process executor
        assert done.returncode == 3, done.stderr  # runs failed: the documented exit code
    if attempts > 1:  # every attempt within 3x the time of a Dask run of the same study without crashes
        calm = _write(
            tmp_path,
            sp.study_text(
                "calm", repetitions=repetitions, algorithms=CRASHING.split('[[algorithms]]\nlabel = "crash"')[0]
            ),
            "calm.toml",
        )
        t0 = time.perf_counter()
        subprocess.run(
            _cmd(
                "run",
                str(calm),
                "--store",
                str(tmp_path / "calm.sqlite"),
                "--executor",
                "dask",
                "--workers",
                "2",
                "--no-progress",
                "--no-tables",
            ),
            check=True,
            capture_output=True,
            timeout=240,
        )
        normal = time.perf_counter() - t0
        print(f"Dask attempts with crashing runs: {', '.join(f'{t:.1f}' for t in times)} s; without: {normal:.1f} s")
        assert max(times) <= 3 * normal, (times, normal)


@slow
def test_dask_records_exactly_the_runs_that_kill_their_worker(tmp_path):
    """One attempt (about 12 s on 2 cores); ten in the test below."""
    _dask_matches_the_process_executor(tmp_path, repetitions=2, attempts=1)


@pytest.mark.slow
def test_dask_with_crashing_runs_ten_times_gives_identical_stores(tmp_path):
    """The issue's acceptance test: 40 runs, 8 of which kill their worker, 10 attempts."""
    _dask_matches_the_process_executor(tmp_path, repetitions=8, attempts=10)


# ---------------------------------------------------------------------- item 9: one runner per store
@slow
def test_a_second_runner_on_the_same_store_is_refused_naming_the_holder(tmp_path):
    text = sp.study_text("two", repetitions=40, algorithms=ONE_ALGORITHM, problems=SLOW.replace("0.005", "0.02"))
    path = _write(tmp_path, text)  # about 8 s of work: the first runner is still busy when the second starts
    store, log = tmp_path / "two.sqlite", tmp_path / "first.txt"
    first = _start(path, store, "--executor", "process", "--workers", "2", log=log)
    kids: list = []
    try:
        _wait_for(lambda: _count(store) >= 1, what="the first runner's first run")
        kids = psutil.Process(first.pid).children(recursive=True)
        second = subprocess.run(
            _cmd("run", str(path), "--store", str(store), "--no-progress"), capture_output=True, text=True, timeout=60
        )
        assert second.returncode == 2
        assert f"is in use by another `study run` (PID {first.pid} on " in second.stderr
        assert second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
        os.kill(first.pid, signal.SIGKILL)  # leaves its lock file behind: a stale lock
        first.wait(timeout=30)
    finally:
        _kill_all(kids if first.poll() is not None else [*kids, psutil.Process(first.pid)])
    assert (tmp_path / "two.sqlite.lock").exists()
    assert _count(store) < 40
    from optframe.studies.store import Store

    with Store(store) as db, db.lock():  # the kernel released the dead runner's lock: no stale lock
        assert f"PID {os.getpid()} on " in (tmp_path / "two.sqlite.lock").read_text()


def test_the_store_lock_is_held_for_the_whole_run(tmp_path):
    from optframe.studies.store import Store, StoreLockedError

    store = tmp_path / "l.sqlite"
    with Store(store) as a, a.lock():
        with Store(store) as b, pytest.raises(StoreLockedError, match=rf"PID {os.getpid()} on "):
            with b.lock():
                pass
    with Store(store) as c, c.lock():  # released when the holder is done
        pass


# ---------------------------------------------------------------------- item 10: disk full
@pytest.fixture
def small_disk(tmp_path):
    """A 256 KiB tmpfs (needs root and mount); skipped with the reason where the machine refuses."""
    where = tmp_path / "small"
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("a size-capped filesystem needs root (mount -t tmpfs)")
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(where)], capture_output=True, text=True
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


@slow
def test_a_full_disk_ends_the_run_with_one_line_and_resume_gives_the_same_store(tmp_path, small_disk):
    text = sp.study_text("full", repetitions=400, algorithms=ONE_ALGORITHM, stopping="max_evals = 60")
    path = _write(tmp_path, text)
    store = small_disk / "full.sqlite"
    proc = subprocess.run(
        _cmd("run", str(path), "--store", str(store), "--executor", "serial", "--no-progress", "--no-tables"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    kept = _count(store)
    assert 0 < kept < 800
    assert lines[0].startswith(f"optframe: error: {store}: the disk is full")
    assert f"{kept} runs are stored and kept" in lines[0] and "run the same command again to resume" in lines[0]
    subprocess.run(["mount", "-o", "remount,size=64m", str(small_disk)], check=True)  # space freed
    resumed = run_study(path, executor="serial", store=store, progress=False)
    assert resumed.skipped == kept and resumed.failed_total == 0
    reference = tmp_path / "reference.sqlite"
    run_study(path, executor="serial", store=reference, progress=False)
    assert sp.snapshot(store) == sp.snapshot(reference)


# ---------------------------------------------------------------------- item 11: read-only stores
def test_a_store_on_a_read_only_filesystem_can_be_reported_and_listed(tmp_path, small_disk, capsys):
    path = _write(tmp_path, sp.study_text("ro", repetitions=2))
    store = small_disk / "ro.sqlite"
    run_study(path, executor="serial", store=store, progress=False)
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    code, out, err = _main(capsys, "list", str(store))
    assert code == 0 and "ro: 12/12 runs (complete)" in out, err
    code, out, err = _main(capsys, "report", str(store), "--format", "csv")
    assert code == 0 and out.startswith("study,problem,algorithm,runs"), err
    # a store in a missing folder of the read-only filesystem: one clear line, no traceback
    nowhere = small_disk / "missing" / "x.sqlite"
    code, _, err = _main(capsys, "run", str(path), "--store", str(nowhere), "--no-progress")
    assert code == 2 and err.startswith(f"optframe: error: cannot create the folder of the store {nowhere}: "), err
    # writing the read-only store itself is refused the same way
    code, _, err = _main(capsys, "run", str(path), "--store", str(store), "--no-progress", "--fresh")
    assert code == 2 and err.startswith("optframe: error: ") and err.count("\n") == 1, err


def test_plots_into_an_existing_file_is_a_clear_error(tmp_path, capsys):
    path = _write(tmp_path, sp.study_text("plots", repetitions=1))
    store = tmp_path / "p.sqlite"
    run_study(path, executor="serial", store=store, progress=False)
    taken = tmp_path / "taken.png"
    taken.write_text("not a folder")
    code, _, err = _main(capsys, "report", str(store), "--plots", str(taken))
    assert code == 2
    assert err == f"optframe: error: --plots {taken}: exists and is not a folder (plots are written into a folder)\n"


# ---------------------------------------------------------------------- item 12: exit code for failed runs
def test_study_run_exits_3_when_runs_failed_and_says_how_many(tmp_path):
    path = _write(tmp_path, sp.study_text("failing", algorithms=FAILING))
    store = tmp_path / "f.sqlite"
    proc = subprocess.run(
        _cmd("run", str(path), "--store", str(store), "--executor", "serial", "--no-progress", "--no-tables"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 3, proc.stderr
    assert "optframe: 4 of 8 runs failed (4 in this session)" in proc.stderr


def test_study_run_exit_code_on_resume_and_on_success(tmp_path, capsys):
    path = _write(tmp_path, sp.study_text("failing", repetitions=1, algorithms=FAILING))
    store = str(tmp_path / "f.sqlite")
    code, _, err = _main(capsys, "run", str(path), "--store", store, "--executor", "serial", "--no-tables")
    assert code == 3 and "optframe: 2 of 4 runs failed (2 in this session)" in err
    # resuming runs nothing, but the study still holds failed runs
    code, _, err = _main(capsys, "run", str(path), "--store", store, "--no-tables")
    assert code == 3 and "2 of 4 runs failed (0 in this session)" in err
    ok = _write(tmp_path, sp.study_text("fine", repetitions=1), "fine.toml")
    code, _, err = _main(
        capsys, "run", str(ok), "--store", str(tmp_path / "ok.sqlite"), "--executor", "serial", "--no-tables"
    )
    assert code == 0 and "runs failed" not in err


# ---------------------------------------------------------------------- item 4: sizes and ranges
def test_absurd_repetitions_are_refused_by_check_and_run(tmp_path, capsys):
    path = _write(tmp_path, sp.study_text("huge", repetitions=100_000_000))
    with pytest.raises(StudyError, match=r"repetitions: 100000000 must be an integer >= 1 and <= 100000"):
        load_study(path)
    code, _, err = _main(capsys, "check", str(path))
    assert code == 2 and "repetitions: 100000000 must be an integer" in err
    code, _, err = _main(capsys, "run", str(path), "--repetitions", "100000000", "--store", str(tmp_path / "h.sqlite"))
    assert code == 2 and "must be an integer in [1, 100000]" in err


def test_too_many_runs_in_total_are_refused(tmp_path):
    grid = """
[[algorithms]]
label = "rs b={b}"
spec = "random_search(batch={b})"
grid = { b = [BATCHES] }
""".replace("BATCHES", ", ".join(str(b) for b in range(1, 201)))
    path = _write(tmp_path, sp.study_text("wide", repetitions=100_000, algorithms=grid))
    with pytest.raises(StudyError, match=r"400 pairs x 100000 repetitions = 40000000 runs is more than 10000000"):
        load_study(path)


def test_tasks_are_expanded_lazily(tmp_path, monkeypatch):
    from optframe.studies import runner
    from optframe.studies.store import Store

    path = _write(tmp_path, sp.study_text("lazy", repetitions=100_000, stopping="max_evals = 5"))
    made = []
    original = runner.RunTask.__init__

    def counting(self, *args, **kwargs):
        made.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(runner.RunTask, "__init__", counting)
    writes = []
    real_write = Store.write

    def write(self, record):
        writes.append(1)
        if len(writes) > 5:
            raise KeyboardInterrupt  # stop after a few runs, as Ctrl-C would
        return real_write(self, record)

    monkeypatch.setattr(Store, "write", write)
    with pytest.raises(KeyboardInterrupt):
        run_study(path, executor="serial", store=tmp_path / "lazy.sqlite", progress=False)
    assert len(made) < 20  # of 1,200,000 runs: only those handed out (and one looked ahead) were built


def test_report_targets_must_be_positive_finite_tolerances(tmp_path, capsys):
    path = _write(tmp_path, sp.study_text("targets", repetitions=1))
    store = tmp_path / "t.sqlite"
    run_study(path, executor="serial", store=store, progress=False)
    for bad in ("-1", "0", "inf", "nan"):
        code, _, err = _main(capsys, "report", str(store), "--targets", bad)
        assert code == 2 and "must be a positive finite tolerance" in err, (bad, err)
