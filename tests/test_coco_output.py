"""BBOB studies: the suite entry, COCO data out of a store, and cocopp reading it.

The evaluation counts COCO's files log are the evaluator's: counted here independently by
wrapping cocoex's evaluation, they equal the store's ``nfev`` and the counts in the .info and
.dat files. cocopp (run as ``python -m cocopp`` in a subprocess, Agg backend, in a temp dir)
reads both algorithms' data on 2 functions x 2 dimensions without an error (in the slow run,
tests/conftest.py, which CI makes; the default run checks the files against the store).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

pytest.importorskip("cocoex")

from optframe.problems.bbob import problem as bbob_problem  # noqa: E402
from optframe.studies import load_study, run_study  # noqa: E402
from optframe.studies.coco import dat_final_counts, logged_evaluations, write_coco_from  # noqa: E402
from optframe.studies.reports import load_runs  # noqa: E402

STUDY = """
name = "bbob_tiny"
seed = 3
repetitions = 2
[[algorithms]]
label = "cma:bipop"
spec = "cma:bipop"
[[algorithms]]
label = "em>bfgs"
spec = "em(m=10, max_iter=30)>bfgs"
[[problems]]
stopping = { max_evals = "{max_evals}" }
[problems.suite]
name = "bbob"
functions = [1, 15]
dimensions = [{ n = 2, max_evals = 300 }, { n = 3, max_evals = 450 }]
instances = "1-2"
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    pytest.importorskip("cma")
    root = tmp_path_factory.mktemp("bbob")
    (root / "tiny.toml").write_text(STUDY)
    calls: dict[str, int] = {}
    original = bbob_problem.BBOBProblem._evaluate

    def counted(self, X):  # an independent count of every point cocoex evaluates
        calls[self.name] = calls.get(self.name, 0) + len(X)
        return original(self, X)

    bbob_problem.BBOBProblem._evaluate = counted
    try:
        run_study(root / "tiny.toml", executor="serial", store=root / "tiny.sqlite", progress=False)
    finally:
        bbob_problem.BBOBProblem._evaluate = original
    folders = write_coco_from(root / "tiny.sqlite", root / "coco")
    return root, calls, folders


def test_suite_entry_expands_functions_dims_instances(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        textwrap.dedent("""
        name = "s"
        [[algorithms]]
        spec = "random_search"
        [[problems]]
        suite = { name = "bbob", functions = "1-24", dimensions = [2, 5, 10, 20], instances = "1-5" }
        stopping = { max_evals = 100 }
        """)
    )
    study = load_study(path)
    assert len(study.problems) == 24 * 4 * 5
    p = study.problems[-1]
    assert (p.label, p.spec) == ("bbob-f24-20d-i5", "bbob:f24(n=20, instance=5)")
    assert p.tags == {"function": 24, "group": "weakly-structured", "n": 20, "instance": 5}


@pytest.mark.parametrize(
    "suite, match",
    [
        ('{ name = "bbob", functions = "0-3", dimensions = [2], instances = "1" }', "each function must be"),
        ('{ name = "bbob", functions = "1-3", dimensions = [], instances = "1" }', "must be a list of dimensions"),
        ('{ name = "bbob", functions = "1-3", dimensions = [2], instances = [1, 1] }', "each instance once"),
        ('{ name = "bbob", functions = "1", dimension = [2], instances = "1" }', "unknown key 'dimension'"),
    ],
)
def test_suite_entry_errors_name_the_bad_value(tmp_path, suite, match):
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "b"\nalgorithms = ["random_search"]\n[[problems]]\nsuite = {suite}\n')
    with pytest.raises(ValueError, match=match):
        load_study(path)


def test_coco_counts_are_the_evaluators(tiny):
    root, calls, folders = tiny
    runs = load_runs(root / "tiny.sqlite")
    assert len(runs) == 2 * 2 * 2 * 2 * 2 and not runs["failed"].any()
    assert sum(calls.values()) == int(runs["nfev"].sum())  # the evaluator counted every evaluation
    for label, folder in folders.items():
        mine = runs[runs["algorithm"] == label]
        logged = logged_evaluations(folder)
        assert sum(sum(v) for v in logged.values()) == int(mine["nfev"].sum())
        assert sorted(logged) == sorted((f, n, i) for f in (1, 15) for n in (2, 3) for i in (1, 2))
        for key, counts in logged.items():
            dat = folder / f"data_f{key[0]}" / f"bbobexp_f{key[0]}_DIM{key[1]}.dat"
            assert dat_final_counts(dat) == [c for k, v in sorted(logged.items()) if k[:2] == key[:2] for c in v]
            budget = 150 * key[1]
            assert all(c == budget for c in counts) or label == "em>bfgs"  # em>bfgs may stop early


def _dat_runs(path):
    """The runs of a .dat file: for each, its Fopt (from the header) and its lines ``(evals, gap, f)``."""
    runs = []
    for line in path.read_text().splitlines():
        if line.startswith("%"):
            runs.append((float(re.search(r"Fopt \(([^)]+)\)", line).group(1)), []))
        else:
            evals, _, gap, f, _ = line.split()
            runs[-1][1].append((int(evals), float(gap), float(f)))
    return runs


def test_dat_lines_are_the_trace(tiny):
    """Every .dat line is a stored trace row (count and best value), in the store's run order
    (instance, then repetition), and every COCO target level the trace reaches is logged at the
    trace's first hit of it: checked against the store, not against the writer's own rule.
    """
    from optframe.studies.reports import load_traces

    root, _, folders = tiny
    runs, traces = load_runs(root / "tiny.sqlite"), load_traces(root / "tiny.sqlite")
    mine = runs[(runs["algorithm"] == "cma:bipop") & runs["problem"].str.startswith("bbob-f1-2d-")]
    mine = mine.assign(instance=[int(p.rsplit("-i", 1)[1]) for p in mine["problem"]])
    mine = mine.sort_values(["instance", "repetition"])
    written = _dat_runs(folders["cma:bipop"] / "data_f1" / "bbobexp_f1_DIM2.dat")
    assert len(written) == len(mine) == 4
    levels = 10.0 ** (np.arange(10, -41, -1) / 5)  # cocopp's targets 1e2 ... 1e-8
    for (fopt, lines), run in zip(written, mine.itertuples(), strict=True):
        assert fopt == pytest.approx(run.f_star, rel=1e-12, abs=1e-12)
        trace = traces[(traces["problem"] == run.problem) & (traces["repetition"] == run.repetition)]
        trace = trace[trace["algorithm"] == "cma:bipop"]
        stored = dict(zip(trace["nfev"].astype(int), trace["best_f"].astype(float), strict=True))
        for evals, gap, f in lines:
            best = stored.get(evals, trace["best_f"].iloc[-1] if evals == run.nfev else None)
            assert best is not None, f"line at {evals} evaluations is no trace row of {run.problem}"
            assert f == pytest.approx(best, rel=1e-9) and gap == pytest.approx(best - run.f_star, rel=1e-8, abs=1e-12)
        logged = [evals for evals, _, _ in lines]
        assert logged == sorted(logged) and logged[-1] == run.nfev
        gaps = trace["best_f"].to_numpy(float) - run.f_star
        for target in levels[levels >= gaps.min()]:
            first = int(trace["nfev"].to_numpy(int)[np.argmax(gaps <= target)])
            assert first in logged, f"{run.problem}: the first hit of {target:.1e} ({first} evaluations) is not logged"


@pytest.mark.slow  # cocopp's start-up and figures: 20-45 s (CI runs it in its slow pass)
def test_cocopp_reads_the_data(tiny, tmp_path):
    pytest.importorskip("cocopp")
    root, _, folders = tiny
    env = {**os.environ, "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "cocopp", "-o", str(tmp_path / "ppdata"), *map(str, folders.values())]
    done = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "ALL done" in done.stdout
    assert (tmp_path / "ppdata" / "index.html").is_file()
    pngs = list((tmp_path / "ppdata").rglob("*.png")) + list((tmp_path / "ppdata").rglob("*.svg"))
    assert pngs, "cocopp drew no figures"


def test_bbob_tables_pool_instances_as_coco_does(tiny):
    from optframe.studies.coco import bbob_tables
    from optframe.studies.metrics import ert, first_hits
    from optframe.studies.reports import load_traces

    root, _, _ = tiny
    runs, traces = load_runs(root / "tiny.sqlite"), load_traces(root / "tiny.sqlite")
    text = bbob_tables(runs, traces)
    assert "| separable | 2 |" in text and "| multimodal | 3 |" in text and "| f15 | 3 |" in text
    g = runs[(runs["algorithm"] == "cma:bipop") & runs["problem"].str.startswith("bbob-f1-2d")]
    hits = first_hits(g, traces, [1e-8])[1e-8].to_numpy(float)
    value = ert(hits, g["nfev"].to_numpy(float))
    row = next(line for line in text.splitlines() if line.startswith("| f1 | 2 |"))
    assert f"{value:.3g}" in row.split("|")[3] and f"({int((~np.isnan(hits)).sum())}/{len(g)})" in row


def test_ecdf_per_dimension_and_group(tiny, tmp_path):
    pytest.importorskip("matplotlib")
    from optframe.studies import report

    root, _, _ = tiny
    rep = report(root / "tiny.sqlite", plots=tmp_path)
    names = sorted(p.name for p in rep.plots)
    assert "bbob_tiny_ecdf_2d.png" in names and "bbob_tiny_ecdf_3d.png" in names


def test_dat_keeps_coco_target_levels_and_tdat_its_checkpoints():
    from optframe.studies.coco import budget_rows, target_rows

    # levels floor(5 log10 gap): 3, 2, -2, -2, -6, -inf (f_opt reached)
    assert target_rows(np.array([5.0, 3.0, 0.5, 0.4, 0.09, 0.0])) == [0, 1, 2, 4, 5]
    assert target_rows(np.array([5.0, 4.9])) == [0, 1]  # the last improvement is always kept
    rows = budget_rows(np.array([1, 3, 10]), nfev=12, dim=2)
    evals = [e for e, _ in rows]
    assert evals[:3] == [1, 2, 3] and evals[-1] <= 12 and evals == sorted(set(evals))
    assert dict(rows)[2] == 0 and dict(rows)[3] == 1 and dict(rows)[10] == 2


def test_the_kept_dat_lines_give_every_coco_targets_first_hit():
    from optframe.studies.coco import target_rows

    rng = np.random.default_rng(0)
    for _ in range(50):
        gaps = np.sort(10 ** rng.uniform(-10, 3, rng.integers(1, 300)))[::-1]  # improvements
        gaps[-1] = 0.0 if rng.random() < 0.3 else gaps[-1]
        evals = np.cumsum(rng.integers(1, 20, gaps.size))
        kept = target_rows(gaps)
        targets = 10.0 ** (np.arange(10, -41, -1) / 5)  # cocopp's 51 levels, 1e2 ... 1e-8
        assert targets.size == 51
        for target in targets:
            full = evals[gaps <= target]
            thin = evals[kept][gaps[kept] <= target]
            assert (full.size == 0 and thin.size == 0) or full[0] == thin[0]


def test_the_command_line_writes_coco_data(tiny, tmp_path, capsys):
    from optframe.cli import main

    root, _, _ = tiny
    assert main(["study", "report", str(root / "tiny.sqlite"), "--printed", "--coco", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert "python -m cocopp" in err and (tmp_path / "c" / "bbob_tables.md").is_file()
    assert sorted(p.name for p in (tmp_path / "c").iterdir() if p.is_dir()) == ["cma_bipop", "em_bfgs"]
    assert (tmp_path / "c" / "em_bfgs" / "bbobexp_f15.info").is_file()
