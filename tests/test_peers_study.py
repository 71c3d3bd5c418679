"""studies/peers_hedar.toml (issue 7): the file is valid and fair, and a tiny slice of it runs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import nlopt
import pytest

from optframe import make_problem
from optframe.studies import load_study, parse_study, report, run_study
from optframe.studies.cli import main as study_cli

if not hasattr(nlopt, "GN_AGS"):  # the study lists nlopt:gn_ags, which needs NLopt's C++ build option
    pytest.skip("the installed NLopt has no GN_AGS", allow_module_level=True)

STUDY = Path(__file__).resolve().parents[1] / "studies" / "peers_hedar.toml"

PAPER = [
    "booth",
    "beale",
    "hump",
    "matyas",
    "sum_squares-5",
    "zakharov-2",
    "levy-2",
    "trid-6",
    "michalewicz-2",
    "michalewicz-5",
]
OURS = ["em-mdfp", "em>bfgs", "em>dfp", "em>scipy:lbfgsb", "random_search"]
PEERS = [
    "scipy:de",
    "scipy:dual_annealing",
    "scipy:shgo",
    "scipy:direct",
    "scipy:basinhopping",
    "nlopt:g_mlsl_lds",
    "nlopt:gn_crs2_lm",
    "nlopt:gn_isres",
    "nlopt:gn_direct_l",
    "nlopt:gn_esch",
    "nlopt:gn_ags",
]


@pytest.fixture(scope="module")
def study():
    return load_study(STUDY)


def test_the_study_file_checks(capsys):
    assert study_cli(["check", str(STUDY)]) == 0
    assert "is valid: 16 algorithms x 63 problems" in capsys.readouterr().out


def test_every_algorithm_gets_the_same_budget_seeds_and_targets(study):
    assert [a.label for a in study.algorithms] == OURS + PEERS
    labels = [p.label for p in study.problems]
    assert labels[:10] == PAPER and len(set(labels)) == len(labels)
    assert study.targets == (1e-1, 1e-3, 1e-6) and study.seed == 2011 and study.start == "none"
    assert all(not a.stopping for a in study.algorithms)  # no algorithm has a budget of its own
    for p in study.problems:
        rules = study.stopping_for(study.algorithms[0], p)
        assert rules == {"target_gap": 1e-8, "max_evals": 2000 * make_problem(p.spec).n}, p.label
        assert study.f_stars[p.label] is not None, p.label  # every ERT is defined


def test_a_tiny_slice_runs_and_the_judge_decides_success(study, tmp_path):
    """One problem (Hump), two algorithms (EM-MDFP and shgo, whose defaults stop at a saddle of
    Hump and call it a success), one repetition, 600 evaluations."""
    algos = [a for a in study.algorithms if a.label in ("em-mdfp", "scipy:shgo")]
    (hump,) = [p for p in study.problems if p.label == "hump"]
    lines = [
        'name = "peers_hedar_slice"',
        f"seed = {study.seed}",
        "repetitions = 1",
        f"targets = {list(study.targets)}",
        "[stopping]",
        "target_gap = 1e-8",
        "max_evals = 600",
    ]
    for kind, entries in (("algorithms", algos), ("problems", [hump])):
        for e in entries:
            lines += [f"[[{kind}]]", f"label = {json.dumps(e.label)}", f"spec = {json.dumps(e.spec)}"]
    store = tmp_path / "slice.sqlite"
    outcome = run_study(parse_study("\n".join(lines)), executor="serial", store=store, progress=False)
    assert (outcome.done, outcome.failed) == (2, 0)

    rep = report(store, plots=None)
    rows = rep.table.xs("peers_hedar_slice", level="study").loc["hump"]
    assert list(rows.index) == ["em-mdfp", "scipy:shgo"]
    assert (rows["nfev"] <= 600).all()
    for algo, row in rows.iterrows():
        # success is the framework's judge: |f - f*| <= 1e-6, whatever the peer claimed
        assert row["success"] == float(abs(row["f best"] - study.f_stars["hump"]) <= 1e-6), algo
    assert rows.loc["em-mdfp", "succ 1e-06"] == 1.0 and rows.loc["em-mdfp", "ERT 1e-06"] <= 600
    assert rows.loc["scipy:shgo", "success"] == 0.0 and math.isinf(rows.loc["scipy:shgo", "ERT 0.1"])


# ---------------------------------------------------------------------- plots of many algorithms
def test_sixteen_algorithms_get_sixteen_looks():
    from optframe.studies.plots import _style

    looks = {tuple(sorted(_style(i).items())) for i in range(16)}
    assert len(looks) == 16


def test_an_ecdf_of_many_algorithms_has_its_legend_beside_the_axes(tmp_path):
    pytest.importorskip("matplotlib")
    import pandas as pd

    from optframe.studies.plots import plot_ecdf

    algos = [f"a{i}" for i in range(12)]
    runs = pd.DataFrame(
        {"study": "s", "algorithm": algos, "problem": "p", "repetition": 0, "f_star": 0.0, "n": 2, "nfev": 100}
    )
    traces = pd.DataFrame(
        {
            "study": "s",
            "algorithm": algos,
            "problem": "p",
            "repetition": 0,
            "i": 0,
            "nfev": range(1, 13),
            "best_f": 1e-9,
        }
    )
    few, many = tmp_path / "few.png", tmp_path / "many.png"
    assert plot_ecdf(runs.head(3), traces.head(3), (1e-3,), few) and plot_ecdf(runs, traces, (1e-3,), many)
    width = {p: int.from_bytes(p.read_bytes()[16:20], "big") for p in (few, many)}  # the PNG header's width
    assert (width[few], width[many]) == (640, 840)
