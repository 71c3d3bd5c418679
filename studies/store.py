"""The study store: one SQLite file (WAL), written only by the parent process.

Tables
    ``studies``  one row per study: name, content hash, the study file's text and parsed data,
                 the ordered algorithm and problem labels, the expected number of runs.
    ``runs``     one row per finished run; primary key ``(study, algorithm, problem, repetition)``.
    ``traces``   the run's trace, one row per improvement ``(i, nfev, best_f)``.

Each run (its row and its trace) is written in one transaction the moment it arrives, so a
process killed at any point leaves every run either complete or absent; the primary key makes
a run impossible to store twice. ``synchronous=NORMAL`` under WAL keeps every committed
transaction across a killed process (only a power cut may lose the last ones).

One runner at a time: ``study run`` holds an exclusive lock (:meth:`Store.lock`, an ``flock``
on ``<store>.lock`` holding the runner's PID) while it works; a second runner is refused with
the holder's PID. The kernel releases the lock when its holder dies, so a killed runner
leaves no stale lock. A full disk ends the run with :class:`StoreFullError` (every stored run
is complete; resuming after freeing space gives the same store). Reports and listings open
the store read-only (``mode=ro``, or ``immutable=1`` when even SQLite's shared-memory file
cannot be made), so a store on a read-only medium can be read.
"""

from __future__ import annotations

import errno
import json
import math
import os
import socket
import sqlite3
import time
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, cast

from optframe.errors import OptframeError

from .record import RunRecord

SCHEMA_VERSION = 1

#: Columns of the ``runs`` table, in order; JSON columns hold lists or tables.
RUN_COLUMNS = (
    ("study", "TEXT NOT NULL"),
    ("algorithm", "TEXT NOT NULL"),
    ("problem", "TEXT NOT NULL"),
    ("repetition", "INTEGER NOT NULL"),
    ("algorithm_spec", "TEXT"),
    ("problem_spec", "TEXT"),
    ("seed", "INTEGER"),
    ("seed_key", "TEXT"),
    ("n", "INTEGER"),
    ("x0", "TEXT"),
    ("x", "TEXT"),
    ("fun", "REAL"),
    ("f_star", "REAL"),
    ("nfev", "INTEGER"),
    ("njev", "INTEGER"),
    ("nit", "INTEGER"),
    ("success", "INTEGER"),
    ("stop_reason", "TEXT"),
    ("message", "TEXT"),
    ("time", "REAL"),
    ("wall_time", "REAL"),
    ("error_type", "TEXT"),
    ("error_message", "TEXT"),
    ("traceback", "TEXT"),
    ("stages", "TEXT"),
    ("extra", "TEXT"),
    ("tags", "TEXT"),
    ("stopping", "TEXT"),
    ("finished_at", "REAL"),
)
JSON_COLUMNS = ("seed_key", "x0", "x", "stages", "extra", "tags", "stopping")
KEY = ["study", "algorithm", "problem", "repetition"]

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS studies (
    name TEXT PRIMARY KEY, hash TEXT NOT NULL, text TEXT, data TEXT, path TEXT,
    algorithms TEXT, problems TEXT, n_runs INTEGER, created_at REAL, optframe_version TEXT);
CREATE TABLE IF NOT EXISTS runs (
    {", ".join(f"{name} {kind}" for name, kind in RUN_COLUMNS)},
    PRIMARY KEY (study, algorithm, problem, repetition)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS traces (
    study TEXT NOT NULL, algorithm TEXT NOT NULL, problem TEXT NOT NULL, repetition INTEGER NOT NULL,
    i INTEGER NOT NULL, nfev INTEGER NOT NULL, best_f REAL,
    PRIMARY KEY (study, algorithm, problem, repetition, i)) WITHOUT ROWID;
"""
_INSERT_RUN = f"INSERT INTO runs ({', '.join(c for c, _ in RUN_COLUMNS)}) VALUES ({', '.join('?' * len(RUN_COLUMNS))})"
_INSERT_TRACE = "INSERT INTO traces VALUES (?, ?, ?, ?, ?, ?, ?)"


class StoreError(OptframeError, ValueError):
    """A store that cannot be used (missing, not a study store, or holding a different study)."""


class ReportError(StoreError):
    """A report that cannot be made (unknown study, missing optional dependency, bad format)."""


class StudyChangedError(StoreError):
    """The store holds runs of a study with the same name but different content."""


class StoreLockedError(StoreError):
    """Another runner is working on the store."""


class StoreFullError(StoreError):
    """The disk holding the store is full; every stored run is kept."""


#: SQLite's primary result code SQLITE_FULL (``sqlite3.SQLITE_FULL``, which Python 3.10 lacks).
_SQLITE_FULL = 13


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` is SQLite's "database or disk is full" (or the OS's ENOSPC)."""
    if isinstance(exc, OSError):
        return exc.errno in (errno.ENOSPC, errno.EDQUOT)
    code = getattr(exc, "sqlite_errorcode", None)  # Python >= 3.11
    if code is not None:
        return bool(code & 0xFF == _SQLITE_FULL)
    return "disk is full" in str(exc) or "database or disk is full" in str(exc)


class Store:
    """A study store at ``path``; ``create=False`` refuses a missing file (for reports)."""

    def __init__(self, path: str | Path, *, create: bool = True):
        self.path = Path(path)
        self.read_only = not create
        self._lock_file: Any = None
        if not create and not self.path.is_file():
            raise StoreError(f"no study store at {self.path}")
        if create:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise StoreError(f"cannot create the folder of the store {self.path}: {exc.strerror or exc}") from None
        try:
            self.db = self._connect_read_only() if not create else self._connect()
            self._init_schema(create)
        except sqlite3.DatabaseError as exc:
            if create and is_disk_full(exc):
                raise StoreFullError(f"{self.path}: the disk is full ({exc}); nothing was written") from None
            if create and "readonly" in str(exc).replace(" ", "").lower():
                raise StoreError(
                    f"{self.path} cannot be written ({exc}): give a --store in a writable place "
                    "(reports and listings read it as it is)"
                ) from None
            raise StoreError(f"{self.path} is not a usable study store: {exc}") from None

    def _connect(self) -> sqlite3.Connection:
        try:
            db = sqlite3.connect(str(self.path), isolation_level=None, timeout=30.0)
        except sqlite3.OperationalError as exc:
            raise StoreError(f"cannot open the store {self.path} for writing: {exc}") from None
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        return db

    def _connect_read_only(self) -> sqlite3.Connection:
        """Read-only: ``mode=ro`` (which needs the WAL's shared-memory file, made if missing),
        else ``immutable=1`` where even that cannot be made (a read-only folder or medium, where
        no runner can be writing).
        """
        uri = self.path.resolve().as_uri()
        try:
            db = sqlite3.connect(f"{uri}?mode=ro", uri=True, isolation_level=None, timeout=30.0)
            db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return db
        except sqlite3.OperationalError:
            return sqlite3.connect(f"{uri}?immutable=1", uri=True, isolation_level=None)

    def _init_schema(self, create: bool) -> None:
        tables = {r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not create and "runs" not in tables:
            raise StoreError(f"{self.path} is not a study store (no runs table)")
        if not create and {"meta", "studies", "traces"} <= tables:  # read as it is: nothing to create
            self._check_version()
            return
        with self.transaction():
            # statement by statement: executescript() would commit the open transaction
            for statement in filter(str.strip, _SCHEMA.split(";")):
                self.db.execute(statement)
            self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        self._check_version()

    def _check_version(self) -> None:
        version = self.db.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()[0]
        if int(version) != SCHEMA_VERSION:
            raise StoreError(
                f"{self.path} has store schema version {version}; this optframe reads version {SCHEMA_VERSION}"
            )

    def close(self) -> None:
        self.db.close()

    def count(self, study: str | None = None) -> int:
        """Runs stored (of ``study``, or of every study)."""
        where, args = ("WHERE study=?", (study,)) if study else ("", ())
        return int(self.db.execute(f"SELECT COUNT(*) FROM runs {where}", args).fetchone()[0])

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the store's runner lock (``<store>.lock``) or raise :class:`StoreLockedError`
        naming the runner that holds it. Where ``fcntl`` does not exist (Windows) nothing is locked.
        """
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not on POSIX
            yield
            return
        path = self.path.with_name(self.path.name + ".lock")
        try:
            f = open(path, "a+", encoding="utf-8")
        except OSError as exc:
            raise StoreError(f"cannot create the lock file {path} of the store: {exc.strerror or exc}") from None
        try:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.seek(0)
                holder = f.read().strip() or "unknown"
                raise StoreLockedError(
                    f"{self.path} is in use by another `study run` ({holder}); wait for it to finish or stop it "
                    "(two runners on one store would compute the same runs twice)"
                ) from None
            f.seek(0)
            f.truncate()
            f.write(f"PID {os.getpid()} on {socket.gethostname()}, since {time.strftime('%Y-%m-%d %H:%M:%S')}\n")
            f.flush()
            yield
        finally:
            f.close()  # releases the lock (the kernel does the same when the holder dies)

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        self.db.execute("BEGIN IMMEDIATE")
        try:
            yield self.db
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        self.db.execute("COMMIT")

    # ------------------------------------------------------------------ studies
    def studies(self) -> list[dict[str, Any]]:
        rows = self.db.execute(
            "SELECT s.name, s.hash, s.path, s.n_runs, s.created_at, s.algorithms, s.problems, "
            "(SELECT COUNT(*) FROM runs r WHERE r.study = s.name), "
            "(SELECT COUNT(*) FROM runs r WHERE r.study = s.name AND r.error_type IS NOT NULL) "
            "FROM studies s ORDER BY s.name"
        ).fetchall()
        keys = ("name", "hash", "path", "n_runs", "created_at", "algorithms", "problems", "done", "failed")
        out = [dict(zip(keys, r, strict=True)) for r in rows]
        for d in out:
            d["algorithms"], d["problems"] = json.loads(d["algorithms"]), json.loads(d["problems"])
        return out

    def study_info(self, name: str) -> dict[str, Any] | None:
        row = self.db.execute(
            "SELECT name, hash, text, data, algorithms, problems, n_runs FROM studies WHERE name=?", (name,)
        ).fetchone()
        if row is None:
            return None
        info = dict(zip(("name", "hash", "text", "data", "algorithms", "problems", "n_runs"), row, strict=True))
        for k in ("data", "algorithms", "problems"):
            info[k] = json.loads(info[k])
        return info

    def begin(self, study: Any, *, fresh: bool = False, retry_failed: bool = False) -> int:
        """Register ``study`` (refusing a changed one unless ``fresh``); returns the runs discarded."""
        from optframe import __version__

        with self.transaction() as db:
            info = self.study_info(study.name)
            if info is not None and info["hash"] != study.hash and not fresh:
                raise StudyChangedError(self._changed_message(study, info))
            dropped = 0
            if info is not None and fresh:
                dropped = self._delete(db, "study=?", (study.name,))
            elif retry_failed:
                dropped = self._delete(db, "study=? AND error_type IS NOT NULL", (study.name,))
            db.execute(
                "INSERT OR REPLACE INTO studies VALUES (?, ?, ?, ?, ?, ?, ?, ?, COALESCE("
                "(SELECT created_at FROM studies WHERE name=?), ?), ?)",
                (
                    study.name,
                    study.hash,
                    study.text,
                    json.dumps(study.data, default=str),
                    _abspath(study.path),
                    json.dumps([a.label for a in study.algorithms]),
                    json.dumps([p.label for p in study.problems]),
                    study.n_runs,
                    study.name if not fresh else None,
                    time.time(),
                    __version__,
                ),
            )
        return dropped

    def _delete(self, db: sqlite3.Connection, where: str, args: tuple[Any, ...]) -> int:
        keys = db.execute(f"SELECT algorithm, problem, repetition FROM runs WHERE {where}", args).fetchall()
        db.executemany(
            "DELETE FROM traces WHERE study=? AND algorithm=? AND problem=? AND repetition=?",
            [(args[0], *k) for k in keys],
        )
        db.execute(f"DELETE FROM runs WHERE {where}", args)
        return len(keys)

    def _changed_message(self, study: Any, info: dict[str, Any]) -> str:
        old, new = info["data"], json.loads(json.dumps(study.data, default=str))
        changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        done = self.db.execute("SELECT COUNT(*) FROM runs WHERE study=?", (study.name,)).fetchone()[0]
        return (
            f"{self.path} holds {done} runs of a different version of study {study.name!r} "
            f"(changed: {', '.join(changed) or 'content'}); run with --fresh (fresh=True) to discard them "
            f"and start over, or give another --store"
        )

    # ------------------------------------------------------------------ runs
    def finished(self, study: str) -> set[tuple[str, str, int]]:
        rows = self.db.execute("SELECT algorithm, problem, repetition FROM runs WHERE study=?", (study,))
        return {(a, p, int(r)) for a, p, r in rows}

    def failed_count(self, study: str) -> int:
        return int(
            self.db.execute("SELECT COUNT(*) FROM runs WHERE study=? AND error_type IS NOT NULL", (study,)).fetchone()[
                0
            ]
        )

    def write(self, record: RunRecord) -> bool:
        """Store one finished run (and its trace) in one transaction; False if it was already stored."""
        record = {**record, "finished_at": record.get("finished_at") or time.time()}
        row = tuple(_column(record, name) for name, _ in RUN_COLUMNS)
        key = row[:4]
        points = zip(record.get("trace_nfev") or (), record.get("trace_f") or (), strict=True)
        trace = [(*key, i, int(nf), _real(bf)) for i, (nf, bf) in enumerate(points)]
        try:
            with self.transaction() as db:
                db.execute(_INSERT_RUN, row)
                db.executemany(_INSERT_TRACE, trace)
        except sqlite3.IntegrityError:
            return False
        return True

    def rows(self, study: str | None = None) -> tuple[list[str], list[tuple[Any, ...]]]:
        names = [c for c, _ in RUN_COLUMNS]
        where, args = ("WHERE study=?", (study,)) if study else ("", ())
        return names, self.db.execute(
            f"SELECT {', '.join(names)} FROM runs {where} ORDER BY study, algorithm, problem, repetition", args
        ).fetchall()

    def trace_rows(self, study: str | None = None) -> list[tuple[Any, ...]]:
        where, args = ("WHERE study=?", (study,)) if study else ("", ())
        return self.db.execute(
            f"SELECT study, algorithm, problem, repetition, i, nfev, best_f FROM traces {where} "
            "ORDER BY study, algorithm, problem, repetition, i",
            args,
        ).fetchall()


def _abspath(path: str) -> str:
    p = Path(path)
    return str(p.resolve()) if p.exists() else path


def _column(record: Mapping[str, object], name: str) -> Any:
    value = record.get(name)
    if name in JSON_COLUMNS:
        return None if value is None else json.dumps(value)
    if name == "success":
        return None if value is None else int(bool(value))
    return value


def _real(v: Any) -> float | None:
    v = float(v)
    return None if math.isnan(v) else v


def decode(names: Iterable[str], row: tuple[Any, ...]) -> RunRecord:
    """A ``runs`` row (of the columns ``names``) as a run record with its JSON columns decoded."""
    out = dict(zip(names, row, strict=True))
    for k in JSON_COLUMNS:
        if k in out and out[k] is not None:
            out[k] = json.loads(out[k])
    return cast(RunRecord, out)  # the columns are the record's keys (tests/test_studies_record.py)
