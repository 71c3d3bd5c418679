"""The run record's type (optframe.studies.record) is the one the runner, store and tables share."""

from __future__ import annotations

from optframe.studies.query import BASE_FIELDS, STAGE_ATTRS
from optframe.studies.record import RunRecord, StageRecord
from optframe.studies.runner import RunTask, crash_record, execute_run
from optframe.studies.store import RUN_COLUMNS

TRACE = {"trace_nfev", "trace_f"}  # kept in the store's traces table, not in runs
DERIVED = {"gap", "failed", "tolerance", "within_tolerance"}  # computed by the tables from the record


def _task(**kw) -> RunTask:
    base = dict(
        study="s",
        algorithm="rs",
        problem="booth",
        repetition=0,
        algorithm_spec="random_search(batch=10)",
        problem_spec="hedar:booth",
        seed=3,
        stopping=(("max_evals", 40),),
    )
    return RunTask(**{**base, **kw})


def test_the_record_type_names_the_store_columns_and_the_trace():
    assert set(RunRecord.__annotations__) == {name for name, _ in RUN_COLUMNS} | TRACE


def test_the_tables_read_record_fields():
    assert set(STAGE_ATTRS) == set(StageRecord.__annotations__)
    assert set(BASE_FIELDS) - DERIVED <= set(RunRecord.__annotations__)


def test_a_finished_run_fills_only_typed_keys():
    rec = execute_run(_task())
    assert "error_type" not in rec, rec.get("traceback")
    assert set(rec) <= set(RunRecord.__annotations__)
    assert {"fun", "nfev", "x", "stages", "trace_nfev", "trace_f", "wall_time"} <= set(rec)
    assert all(set(s) == set(StageRecord.__annotations__) for s in rec["stages"])
    assert rec["nfev"] == 40 and len(rec["trace_nfev"]) == len(rec["trace_f"])


def test_failed_and_crashed_runs_fill_only_typed_keys():
    failed = execute_run(_task(problem_spec="hedar:no_such_function"))
    assert failed["error_type"] and set(failed) <= set(RunRecord.__annotations__)
    crashed = crash_record(_task(), "WorkerCrashed", "gone")
    assert crashed["error_type"] == "WorkerCrashed" and set(crashed) <= set(RunRecord.__annotations__)
