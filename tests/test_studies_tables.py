"""Study-file features for the paper's studies: suites (include), per-algorithm problem lists,
grids with points, the [report] tables (fields, aggregations, across, solutions), the
repetitions override, and the runner's chunking per (algorithm, problem)."""

from __future__ import annotations

import textwrap
from collections import deque

import numpy as np
import pytest

from optframe.studies import StudyError, Suite, expand, load_study, parse_study, run_study
from optframe.studies.cli import main
from optframe.studies.reports import report
from optframe.studies.runner import Chunker
from optframe.studies.tables import (
    TableSpecError,
    aggregate,
    build_table,
    parse_column,
    parse_condition,
    parse_field,
    parse_report,
)

import _study_problems as sp


@pytest.fixture(autouse=True)
def _no_test_plugins_left():
    yield
    sp.unregister()


def write(path, text):
    path.write_text(textwrap.dedent(text))
    return path


def study(name="tiny", *, report="", algorithms=None, problems=None, repetitions=2, stopping="max_evals = 200"):
    return (
        sp.study_text(name, repetitions=repetitions, algorithms=algorithms, problems=problems, stopping=stopping)
        + report
    )


REPORT = """
[report]
print = ["by-batch", "results"]

[[report.tables]]
name = "by-batch"
title = "by batch size"
rows = ["tags.b"]
where = "tags.b >= 5"
[report.tables.columns]
"runs" = "count(fun)"
"f mean" = "mean(fun)"
"solved" = "frac(gap <= 0.1)"
"dist" = "max(extra.distance)"
"first stage nfev" = "first(stages[0].nfev)"
"nfev of solved" = "mean(nfev where gap <= 0.1)"
"""


# ---------------------------------------------------------------------- fields and columns
def test_fields_conditions_and_columns_parse():
    assert parse_field("fun").kind == "base"
    f = parse_field("stages[-1].nit")
    assert (f.kind, f.name, f.index) == ("stage", "nit", -1)
    assert parse_field("extra.position_error").label == "position_error"
    assert parse_field("tags.lambda").label == "lambda"
    c = parse_condition("tags.part == em-mdfp")
    assert (c.op, c.value) == ("==", "em-mdfp")
    assert parse_condition("gap <= 1e-6").value == 1e-6
    col = parse_column("x", "mean(time where within_tolerance)")
    assert col.agg == "mean" and col.only.field.name == "within_tolerance"
    for bad in ("fun", "avg(fun)", "mean(nope)", "mean(stages[0].colour)", "mean(fun <= x)"):
        with pytest.raises(TableSpecError):
            parse_column("c", bad)


def test_aggregations_skip_missing_values():
    vals = [1.0, None, 3.0, float("nan")]
    assert aggregate(vals, "count") == 2 and aggregate(vals, "mean") == 2.0 and aggregate(vals, "max") == 3.0
    assert aggregate([True, False, None, True], "frac") == "2/3"
    assert aggregate([True, False, True, True], "rate") == 0.75
    assert aggregate(["gtol", "max_iter", "gtol"], "counts") == "gtol 2, max_iter 1"
    assert aggregate([None, "a"], "first") == "a"
    assert aggregate([], "frac") is None and np.isnan(aggregate([2.0], "std"))


def test_report_sections_are_validated_with_every_mistake_named(tmp_path):
    bad = """
[report]
print = ["nope"]
colour = 1

[[report.tables]]
name = "t"
rows = ["tags.b", "bogus"]
tolerance = 1.0
[report.tables.columns]
"a" = "avg(fun)"
"""
    with pytest.raises(StudyError) as info:
        load_study(write(tmp_path / "s.toml", study(report=bad)))
    text = str(info.value)
    for piece in (
        "report.colour",
        "report.print",
        "'nope'",
        "report.tables[0].rows",
        "bogus",
        "report.tables[0].columns.a",
        "avg",
        "report.tables[0].tolerance",
    ):
        assert piece in text, piece
    with pytest.raises(TableSpecError):
        parse_report({"tables": [{"name": "results", "columns": {"a": "mean(fun)"}}]})


# ---------------------------------------------------------------------- study file features
def test_algorithms_can_run_on_some_problems_only(tmp_path):
    algos = """
[[algorithms]]
label = "everywhere"
spec = "random_search(batch=20)"

[[algorithms]]
label = "on {p}"
spec = "random_search(batch=5)"
problems = ["{p}"]
grid = { p = ["sphere3"] }
"""
    s = load_study(write(tmp_path / "s.toml", study(algorithms=algos)))
    assert [(a.label, p.label) for a, p in s.pairs()] == [
        ("everywhere", "sphere2"),
        ("everywhere", "sphere3"),
        ("on sphere3", "sphere3"),
    ]
    assert s.n_runs == 3 * 2 == len(expand(s))
    with pytest.raises(StudyError, match=r"algorithms\[1\].*problems.*unknown problem label 'sphere4'"):
        load_study(write(tmp_path / "b.toml", study(algorithms=algos.replace('"sphere3"]', '"sphere4"]'))))
    with pytest.raises(StudyError, match="problems belongs to an algorithm"):
        load_study(
            write(
                tmp_path / "c.toml",
                study(
                    problems="""
[[problems]]
label = "sphere2"
spec = "studytest:sphere(n=2)"
problems = ["x"]
"""
                ),
            )
        )


def test_a_grid_axis_of_tables_varies_its_names_together(tmp_path):
    probs = """
[[problems]]
label = "n={n} k={k}"
spec = "studytest:sphere(n={n})"
stopping = { max_evals = "{budget}" }
grid.eps = [{ k = 1, budget = 100 }, { k = 2, budget = 300 }]
grid.n = [2, 3, 4]
"""
    s = load_study(write(tmp_path / "s.toml", study(problems=probs)))
    assert [p.label for p in s.problems] == ["n=2 k=1", "n=3 k=1", "n=4 k=1", "n=2 k=2", "n=3 k=2", "n=4 k=2"]
    assert s.problems[4].stopping == {"max_evals": 300} and s.problems[4].tags == {"k": 2, "budget": 300, "n": 3}
    clash = probs.replace("grid.n = [2, 3, 4]", "grid.k = [2, 3, 4]")
    with pytest.raises(StudyError, match="grid name 'k' is also set by 'eps'"):
        load_study(write(tmp_path / "b.toml", study(problems=clash)))


def test_the_report_section_is_not_part_of_the_hash(tmp_path):
    a = load_study(write(tmp_path / "a.toml", study()))
    b = load_study(write(tmp_path / "b.toml", study(report=REPORT)))
    assert a.hash == b.hash and b.report.printed == ("by-batch", "results")
    assert load_study(write(tmp_path / "c.toml", study(repetitions=3))).hash != a.hash


def test_repetitions_override_names_its_own_store(tmp_path):
    path = write(tmp_path / "s.toml", study())
    s = load_study(path, repetitions=5)
    assert s.repetitions == 5 and str(s.default_store) == "results/tiny-r5.sqlite"
    assert str(load_study(path).default_store) == "results/tiny.sqlite"
    with pytest.raises(StudyError, match="override 0"):
        load_study(path, repetitions=0)


# ---------------------------------------------------------------------- suites
def suite_files(tmp_path):
    (tmp_path / "parts").mkdir()
    write(tmp_path / "parts" / "a.toml", study("part-a", report=REPORT))
    write(tmp_path / "parts" / "b.toml", study("part-b", repetitions=1))
    write(tmp_path / "inner.toml", 'name = "inner"\ninclude = ["parts/b.toml"]\n')
    return write(
        tmp_path / "suite.toml", 'name = "suite"\ndescription = "two parts"\ninclude = ["parts/a.toml", "inner.toml"]\n'
    )


def test_a_suite_loads_its_studies_in_order(tmp_path):
    s = load_study(suite_files(tmp_path))
    assert isinstance(s, Suite) and [p.name for p in s.studies] == ["part-a", "part-b"]
    assert s.n_runs == 12 + 6 and str(s.default_store) == "results/suite.sqlite"
    r = load_study(tmp_path / "suite.toml", repetitions=1)
    assert r.n_runs == 6 + 6 and str(r.default_store) == "results/suite-r1.sqlite"


def test_bad_suites_are_refused_before_anything_runs(tmp_path):
    suite_files(tmp_path)
    cases = {
        'name = "s"\ninclude = ["parts/a.toml", "missing.toml"]\n': r"include\[1\].*no such study file",
        'name = "s"\ninclude = ["parts/a.toml", "parts/a.toml"]\n': "study name 'part-a' is used by",
        'name = "s"\ninclude = ["loop.toml"]\n': "includes itself",
        'name = "s"\ninclude = []\n': "non-empty list",
        'name = "s"\ninclude = ["parts/a.toml"]\nrepetitions = 3\n': "a suite file, with include, holds only",
    }
    for text, message in cases.items():
        path = write(tmp_path / "loop.toml", text)
        with pytest.raises(StudyError, match=message):
            load_study(path)


def test_a_suite_runs_in_one_store_and_prints_each_studys_tables(tmp_path, capsys):
    path = suite_files(tmp_path)
    store = tmp_path / "suite.sqlite"
    assert main(["run", str(path), "--store", str(store), "--executor", "serial"]) == 0
    out = capsys.readouterr().out
    assert "## Study `part-a`" in out and "### by batch size" in out and "### Results (runs without error)" in out
    assert "part-b" not in out  # part-b prints nothing: no report section
    rep = report(path, store=store)
    assert [s["name"] for s in rep.studies] == ["part-a", "part-b"]
    table = rep.custom["part-a"][0].parts[0][1]
    assert list(table.columns) == ["b", "runs", "f mean", "solved", "dist", "first stage nfev", "nfev of solved"]
    assert list(table["b"]) == [5, 50] and list(table["runs"]) == [4, 4]  # where: runs without tag b left out
    assert main(["run", str(path), "--store", str(store), "--executor", "serial", "--no-tables"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["check", str(path)]) == 0
    assert "suite 'suite' is valid: 2 studies" in capsys.readouterr().out


def test_a_report_section_edited_after_the_runs_needs_no_new_run(tmp_path):
    path = write(tmp_path / "s.toml", study())
    store = tmp_path / "s.sqlite"
    run_study(path, executor="serial", store=store)
    write(path, study(report=REPORT))
    assert run_study(path, executor="serial", store=store).done == 0  # same hash: nothing to run
    rep = report(path, store=store)
    assert rep.printed["tiny"] == ("by-batch", "results") and "### by batch size" in rep.printed_markdown()


# ---------------------------------------------------------------------- tables on runs
def runs_frame(rows):
    import pandas as pd

    base = {
        "study": "s",
        "algorithm": "a",
        "problem": "p",
        "repetition": 0,
        "f_star": 0.0,
        "nfev": 10,
        "njev": 0,
        "nit": 1,
        "time": 0.1,
        "success": True,
        "stop_reason": "gtol",
        "failed": False,
        "tags": {},
        "stopping": {},
        "extra": None,
        "stages": None,
        "x": None,
        "problem_spec": "studytest:sphere(n=2)",
        "n": 2,
    }
    return pd.DataFrame([{**base, **r} for r in rows])


def test_across_spreads_a_column_over_the_values_of_a_field():
    spec = parse_report(
        {"tables": [{"name": "t", "rows": ["problem"], "across": "algorithm", "columns": {"ok": "frac(success)"}}]}
    ).tables[0]
    runs = runs_frame(
        [
            {"problem": "p", "algorithm": "a", "success": True},
            {"problem": "p", "algorithm": "b", "success": False},
            {"problem": "q", "algorithm": "b", "success": True},
        ]
    )
    df = build_table(runs, spec).parts[0][1]
    assert list(df.columns) == ["problem", "a", "b"]
    assert df.iloc[0].to_dict() == {"problem": "p", "a": "1/1", "b": "0/1"}
    assert df.iloc[1]["b"] == "1/1" and df.iloc[1].isna()["a"]  # q has no run of a


def test_a_solutions_table_clusters_points_and_matches_references():
    sp.register()
    import optframe

    spec = parse_report(
        {
            "tables": [
                {
                    "name": "sol",
                    "kind": "solutions",
                    "degrees": True,
                    "tolerance": 0.5,
                    "match": 1.0,
                    "reference": [[17.2, -180.0], [100.0, 100.0], [0.0, 0.0]],
                    "columns": {"runs ok": "frac(success)", "d": "max(extra.distance)"},
                }
            ]
        }
    ).tables[0]
    a, b = np.radians([17.1887, 179.9]), np.radians([0.0, 0.0])
    runs = runs_frame(
        [
            {"x": list(a), "fun": 0.1},
            {"x": list(np.radians([17.2, -179.8])), "fun": 0.2},
            {"x": list(b), "fun": 0.3, "success": False},
        ]
    )
    built = build_table(runs, spec, optframe.make_problem)
    (head, found), (_, refs) = built.parts
    assert "2 distinct points from 3 runs" in head
    assert list(found["runs"]) == [2, 1] and list(found["runs ok"]) == ["2/2", "0/1"]
    assert found["x2 (deg)"].iloc[0] == pytest.approx(179.9)  # the best run represents its solution
    assert list(refs["nearest #"]) == [1, 1, 2] and list(refs["within 1"]) == ["yes", "no", "yes"]
    assert refs["max |diff|"].iloc[0] == pytest.approx(0.1, abs=0.02)  # -180 and 179.9 are 0.1 apart
    shift = 0.3  # the studytest sphere's optimum: the reference's own distance comes from run_metrics
    assert refs["d"].iloc[2] == pytest.approx(np.hypot(shift, shift))
    text = built.to_markdown()
    assert "17.1887" in text and "179.9000" in text  # coordinates keep 4 decimals


# ---------------------------------------------------------------------- chunking
def test_chunks_are_sized_per_algorithm_and_problem():
    s = parse_study(study(repetitions=40, stopping="max_evals = 50"), "inline.toml")
    tasks = [t for t in expand(s) if t.problem == "sphere2"][:80]  # 40 of "rs", then 40 of "rs b=5"
    chunker = Chunker()
    queue = deque(tasks)
    assert len(chunker.take(queue)) == 1  # nothing known yet: one run per message
    for t in tasks[:2]:
        chunker.seen({"study": t.study, "algorithm": t.algorithm, "problem": t.problem, "wall_time": 2.0**-10})
    queue = deque(tasks[2:])
    chunk = chunker.take(queue)
    assert len(chunk) == 20 and all(t.algorithm == "rs" for t in chunk)  # 20 ms of ~1 ms runs
    queue = deque(tasks[38:])
    chunk = chunker.take(queue)
    assert [t.algorithm for t in chunk] == ["rs", "rs"]  # stops where an unmeasured pair begins


def test_a_table_spec_error_is_an_optframe_error():
    from optframe.errors import OptframeError

    assert issubclass(TableSpecError, OptframeError) and issubclass(TableSpecError, ValueError)
