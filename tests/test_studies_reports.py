"""Study reports on a small fixed store: ERT and success rates by hand, formats, plots (issue 6)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pandas as pd
import pytest

from optframe.studies import Store, StoreError, load_runs, parse_study, report
from optframe.studies.metrics import ert
from optframe.studies.reports import ReportError

import _study_problems as sp


@pytest.fixture(autouse=True)
def _no_test_plugins_left():
    """The test plugins (one of them ends its process) must not stay registered for other tests."""
    yield
    sp.unregister()


ALGOS = """
[[algorithms]]
label = "A"
spec = "random_search"

[[algorithms]]
label = "B"
spec = "random_search(batch=10)"
"""
PROBLEMS = """
[[problems]]
label = "P"
spec = "studytest:sphere(n=2)"
"""

# (algorithm, repetition): (nfev, fun, trace [(nfev, best f)], error, tags)
RUNS = {
    ("A", 0): (100, 1e-4, [(1, 1.0), (10, 0.05), (50, 1e-4)], None, {"tolerance": 0.1, "step": 0.5}),
    ("A", 1): (200, 0.05, [(5, 0.5), (120, 0.05)], None, {"tolerance": 0.001, "step": 0.5}),
    ("A", 2): (300, 0.5, [(1, 2.0), (30, 0.5)], None, {"tolerance": 0.1, "step": 0.5}),
    ("B", 0): (None, None, [], "RuntimeError", {"tolerance": 0.1, "step": 1.0}),
    ("B", 1): (80, 2e-3, [(40, 2e-3)], None, {"tolerance": 0.001, "step": 1.0}),
    ("B", 2): (80, 0.2, [(80, 0.2)], None, {"tolerance": 0.1, "step": 1.0}),
}


def record(algo, rep, nfev, fun, trace, error, tags):
    rec = {
        "study": "fixed",
        "algorithm": algo,
        "problem": "P",
        "repetition": rep,
        "algorithm_spec": "random_search",
        "problem_spec": "studytest:sphere(n=2)",
        "seed": 1,
        "seed_key": ["fixed", algo, "P", rep],
        "n": 2,
        "f_star": 0.0,
        "tags": tags,
        "stopping": {},
    }
    if error:
        rec.update(error_type=error, error_message="boom")
        return rec
    rec.update(
        x=[0.3, 0.3],
        fun=fun,
        nfev=nfev,
        njev=nfev // 10,
        nit=nfev // 10,
        success=fun <= 1e-3,
        stop_reason="budget",
        message="",
        time=nfev / 1000,
        trace_nfev=[t[0] for t in trace],
        trace_f=[t[1] for t in trace],
        stages=[{"spec": "random_search", "fun": fun, "nfev": nfev}],
    )
    return rec


@pytest.fixture
def store(tmp_path):
    text = sp.study_text(name="fixed", repetitions=3, algorithms=ALGOS, problems=PROBLEMS).replace(
        "targets = [1e-1, 1e-2]", "targets = [1e-1, 1e-3]"
    )
    (tmp_path / "fixed.toml").write_text(text)
    study = parse_study(text, str(tmp_path / "fixed.toml"))
    path = tmp_path / "fixed.sqlite"
    with Store(path) as db:
        db.begin(study)
        for (algo, rep), values in RUNS.items():
            assert db.write(record(algo, rep, *values))
        assert not db.write(record("A", 0, *RUNS["A", 0]))  # a run is never stored twice
    return path


def test_ert_follows_coco():
    assert ert(np.array([10.0, 120.0, np.nan]), np.array([100.0, 200.0, 300.0])) == (10 + 120 + 300) / 2
    assert ert(np.array([np.nan, np.nan]), np.array([5.0, 5.0])) == math.inf


def test_success_rates_and_ert_by_hand(store):
    t = report(store).table.loc["fixed"]
    a, b = t.loc[("P", "A")], t.loc[("P", "B")]
    # A: hits of 0.1 at 10 and 120 (rep 2 never: 300 evaluations); 1e-3 only rep 0, at 50
    assert (a["runs"], a["failed"]) == (3, 0)
    assert a["succ 0.1"] == pytest.approx(2 / 3) and a["ERT 0.1"] == pytest.approx((10 + 120 + 300) / 2)
    assert a["succ 0.001"] == pytest.approx(1 / 3) and a["ERT 0.001"] == pytest.approx(50 + 200 + 300)
    assert a["success"] == pytest.approx(1 / 3)
    funs = np.array([1e-4, 0.05, 0.5])
    assert (a["f best"], a["f median"]) == (1e-4, 0.05)
    assert a["f mean"] == pytest.approx(funs.mean()) and a["f std"] == pytest.approx(funs.std(ddof=1))
    assert a["nfev"] == pytest.approx(200) and a["njev"] == pytest.approx(20) and a["time"] == pytest.approx(0.2)
    # B: one run failed (left out of the statistics); 0.1 reached by rep 1 at 40, rep 2 ends at 80
    assert (b["runs"], b["failed"]) == (3, 1)
    assert b["succ 0.1"] == 0.5 and b["ERT 0.1"] == pytest.approx((40 + 80) / 1)
    assert b["succ 0.001"] == 0.0 and b["ERT 0.001"] == math.inf
    assert b["nfev"] == 80


def test_rows_follow_the_study_file_order_and_targets_can_be_overridden(store):
    rep = report(store, targets=[1.0])
    assert list(rep.table.index) == [("fixed", "P", "A"), ("fixed", "P", "B")]
    assert rep.table.loc[("fixed", "P", "A"), "succ 1"] == 1.0
    # first hits of |f| <= 1: rep 0 at 1 (f = 1.0), rep 1 at 5, rep 2 at 30 (its first value 2.0 misses)
    assert rep.table.loc[("fixed", "P", "A"), "ERT 1"] == pytest.approx((1 + 5 + 30) / 3)


def test_markdown_csv_latex(store, tmp_path):
    rep = report(store)
    md = rep.render("markdown")
    assert "## Study `fixed`" in md and "| problem   | algorithm   |" in md
    assert "Failed runs (1)" in md and "RuntimeError" in md and "6 of 6 runs stored, 1 failed" in md
    csv = rep.render("csv")
    df = pd.read_csv(pd.io.common.StringIO(csv))
    assert list(df["algorithm"]) == ["A", "B"] and df.loc[0, "ERT 0.1"] == pytest.approx(215.0)
    latex = rep.render("latex")
    assert "\\begin{tabular}" in latex and "215" in latex
    out = tmp_path / "t.csv"
    assert rep.render("csv", out) is None and out.read_text() == csv
    with pytest.raises(ReportError, match="unknown report format"):
        rep.render("html")


def test_parquet_is_an_optional_extra(store, tmp_path, monkeypatch):
    rep = report(store)
    with pytest.raises(ReportError, match="binary format"):
        rep.render("parquet")
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # as if pyarrow were not installed
    with pytest.raises(ReportError, match=r"pip install 'optframe\[parquet\]'"):
        rep.render("parquet", tmp_path / "t.parquet")


def test_parquet_round_trip(store, tmp_path):
    pytest.importorskip("pyarrow")
    rep = report(store)
    rep.render("parquet", tmp_path / "t.parquet")
    back = pd.read_parquet(tmp_path / "t.parquet")
    assert list(back["algorithm"]) == ["A", "B"]


def test_report_from_a_study_file_and_unknown_study(store, tmp_path, monkeypatch):
    from optframe.studies.reports import resolve

    assert resolve(tmp_path / "fixed.toml", None, store) == (store, "fixed")
    assert report(tmp_path / "fixed.toml", store=store).table.shape[0] == 2
    monkeypatch.chdir(tmp_path)  # a study file's default store is results/<name>.sqlite
    with pytest.raises(StoreError, match="no study store at results/fixed.sqlite"):
        report("fixed.toml")
    with pytest.raises(ReportError, match="no such study file"):
        report("missing.toml")
    with pytest.raises(ReportError, match="holds no study 'other'"):
        report(store, study="other")


def test_every_plot_is_a_nonempty_png(store, tmp_path):
    pytest.importorskip("matplotlib")
    rep = report(store, plots=tmp_path / "plots")
    names = sorted(p.name for p in rep.plots)
    assert names == ["fixed_convergence.png", "fixed_ecdf.png", "fixed_precision_time.png", "fixed_step_sizes.png"]
    for p in rep.plots:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert "![fixed_ecdf]" in rep.to_markdown()


def test_plots_of_a_real_study(tmp_path):
    pytest.importorskip("matplotlib")
    from optframe.studies import run_study

    path = tmp_path / "s.toml"
    path.write_text(
        sp.study_text(
            algorithms="""
[[algorithms]]
label = "rs step={step}"
spec = "random_search(batch={step})"
grid = { step = [5, 50] }
""",
            extra='start = "uniform"',
        )
    )
    run_study(path, executor="serial", store=tmp_path / "s.sqlite", progress=False)
    rep = report(tmp_path / "s.sqlite", plots=tmp_path / "plots")
    # no tolerance tags or target_gap: no precision plot; the grid's "step" tags give the step plot
    assert sorted(p.name for p in rep.plots) == ["tiny_convergence.png", "tiny_ecdf.png", "tiny_step_sizes.png"]
    runs = load_runs(tmp_path / "s.sqlite")
    assert len(runs) == 8 and not runs["failed"].any()


def test_a_problem_without_known_optimum(tmp_path):
    pytest.importorskip("matplotlib")
    from optframe.studies import run_study

    path = tmp_path / "s.toml"
    path.write_text(
        sp.study_text(
            problems="""
[[problems]]
label = "unknown optimum"
spec = "studytest:nostar"
""",
            extra='start = "uniform"',
        )
    )
    run_study(path, executor="serial", store=tmp_path / "s.sqlite", progress=False)
    rep = report(tmp_path / "s.sqlite", plots=tmp_path / "plots")
    row = rep.table.loc[("tiny", "unknown optimum", "rs")]
    assert row["runs"] == 2 and row["f best"] >= 1.0
    assert math.isnan(row["succ 0.1"]) and math.isnan(row["ERT 0.1"])  # nothing to judge against
    assert sorted(p.name for p in rep.plots) == ["tiny_convergence.png", "tiny_ecdf.png"]


def test_step_plot_counts_the_last_stages_steps():
    """Figs. 8-11 plot the error against MDFP's steps: a trace point at evaluation nfev of a
    two-stage run is step nfev - (evaluations of the first stage) - 1; a one-stage run starts at 0."""
    from optframe.studies.plots import last_stage_steps

    key = {"study": "s", "algorithm": "a", "problem": "p"}
    runs = pd.DataFrame(
        [
            {**key, "repetition": 0, "nfev": 150, "stages": [{"nfev": 100}, {"nfev": 50}]},
            {**key, "repetition": 1, "nfev": 21, "stages": [{"nfev": 21}]},
        ]
    )
    traces = pd.DataFrame(
        [
            {**key, "repetition": 0, "nfev": 10, "best_f": 1.0},  # found by the first stage
            {**key, "repetition": 0, "nfev": 101, "best_f": 0.5},  # the last stage's start point: step 0
            {**key, "repetition": 0, "nfev": 150, "best_f": 0.1},  # its 49th and last step
            {**key, "repetition": 1, "nfev": 1, "best_f": 2.0},
            {**key, "repetition": 1, "nfev": 21, "best_f": 0.2},
        ]
    )
    steps_runs, steps_traces = last_stage_steps(runs, traces)
    assert steps_traces["nfev"].tolist() == [-91, 0, 49, 0, 20]
    assert steps_runs["nfev"].tolist() == [49, 20]


def test_simulated_restarts_are_cocos_bootstrap_and_agree_with_ert():
    from optframe.studies.plots import simulated_runtimes

    rng = np.random.default_rng(0)
    # every run hit: the samples are the hit times themselves
    all_hit = simulated_runtimes(np.array([10.0, 20.0, 30.0]), np.array([50.0, 50.0, 50.0]), rng, 500)
    assert set(all_hit) <= {10.0, 20.0, 30.0} and len(set(all_hit)) == 3
    # no run hit: no finite runtime
    assert np.isinf(simulated_runtimes(np.array([np.nan, np.nan]), np.array([5.0, 7.0]), rng, 10)).all()
    # a mix: each sample is some failed budgets plus one hit, and the mean tends to ERT
    hits, totals = np.array([40.0, np.nan, 100.0, np.nan, np.nan]), np.array([60.0, 200.0, 150.0, 300.0, 250.0])
    samples = simulated_runtimes(hits, totals, np.random.default_rng(1), 200_000)
    assert abs(samples.mean() / ert(hits, totals) - 1.0) < 0.01
    # failed budgets are multiples of 50 and the hits are 40 or 100: a sample is 40 or 0 modulo 50
    assert set(np.unique(samples % 50.0)) <= {0.0, 40.0} and samples.min() == 40.0
    # reproducible from the generator
    again = simulated_runtimes(hits, totals, np.random.default_rng(1), 200_000)
    np.testing.assert_array_equal(samples, again)
