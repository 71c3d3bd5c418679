"""The closing summary of ``optframe study run`` (``[report] summary``, studies/summary.py)
and its wide-table rule: the paper's main job ends with one screen that says what was
reproduced, what differs and why, and where the full explanation is."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from optframe.studies import parse_study
from optframe.studies import study as study_module
from optframe.studies.cli import main
from optframe.studies.model import Suite
from optframe.studies.query import parse_condition
from optframe.studies.study import StudyError, load_study, tomllib
from optframe.studies.summary import parse_line, render_line

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "studies" / "paper.toml"
PARTS = ROOT / "studies" / "paper"

STUDY = """
name = "summ"
seed = 1
repetitions = 3
targets = [1e-6]
[stopping]
max_evals = 300
[[algorithms]]
label = "rs"
spec = "random_search(batch=20)"
[[problems]]
label = "booth"
spec = "hedar:booth"
tags = { paper_nfev = 300 }
[report]
print = ["t"]
#SUMMARY
[[report.tables]]
name = "t"
[report.tables.columns]
"nfev" = "mean(nfev)"
"""


def _with_summary(line: str) -> str:
    return STUDY.replace("#SUMMARY", f"summary = [{line}]")


def test_a_summary_line_is_computed_from_the_runs(tmp_path, capsys):
    path = tmp_path / "summ.toml"
    path.write_text(
        _with_summary(
            '"runs {count(fun)}, nfev as tagged in {frac(nfev == tags.paper_nfev)}, '
            'mean {mean(nfev):.1f}, rows {rows(t)}, cell {cell(t, 1, 1, nfev):g}, {{braces}}"'
        )
    )
    assert main(["run", str(path), "--executor", "serial", "--store", str(tmp_path / "s.sqlite"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().endswith("runs 3, nfev as tagged in 3/3, mean 300.0, rows 1, cell 300, {braces}")
    assert main(["report", str(path), "--store", str(tmp_path / "s.sqlite"), "--printed"]) == 0  # the same text
    assert capsys.readouterr().out.rstrip().endswith("rows 1, cell 300, {braces}")


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("{mean(nope)}", "unknown field 'nope'"),
        ("{frobnicate(fun)}", "unknown aggregation"),
        ("{rows(missing)}", "no table 'missing'"),
        ("{cell(t, 0, 1, nfev)}", "part 0 must be a whole number from 1"),
        ("{cell(t, 1)}", "takes four arguments"),
        ("an unmatched { brace", "unmatched brace"),
    ],
)
def test_a_bad_summary_line_fails_validation_naming_it(line, message):
    with pytest.raises(StudyError, match="report.summary") as err:
        parse_study(_with_summary(f'"{line}"'))
    assert message in str(err.value)


def test_a_field_compares_with_another_field_of_the_same_run():
    runs = pd.DataFrame({"nit": [5, 6, None], "tags": [{"p": 5}, {"p": 5}, {"p": 5}]})
    cond = parse_condition("nit == tags.p")
    assert cond.text == "nit == tags.p"
    assert render_line(parse_line("{frac(nit == tags.p)}"), runs, {}) == "1/2"  # a missing value is skipped
    assert parse_condition("stop_reason == budget").value == "budget"  # a bare word is still a string


def test_a_suite_summary_is_plain_text(tmp_path):
    (tmp_path / "part.toml").write_text(STUDY)
    suite = tmp_path / "suite.toml"
    suite.write_text('name = "s"\ninclude = ["part.toml"]\n[report]\nsummary = ["see README"]\n')
    assert isinstance(load_study(suite), Suite)
    suite.write_text('name = "s"\ninclude = ["part.toml"]\n[report]\nsummary = ["{count(fun)}"]\n')
    with pytest.raises(StudyError, match="plain text"):
        load_study(suite)
    suite.write_text('name = "s"\ninclude = ["part.toml"]\n[report]\nprint = ["t"]\n')
    with pytest.raises(StudyError, match="holds only summary"):
        load_study(suite)


def test_bad_widths_are_refused(capsys):
    with pytest.raises(SystemExit):
        main(["run", str(PAPER), "--width", "10"])
    assert "too narrow" in capsys.readouterr().err


# ---------------------------------------------------------------------- the paper's main job, tiny
def _data(path: Path) -> dict[str, Any]:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def _tiny_overrides() -> dict[str, dict[str, Any]]:
    """Each part of the paper suite shrunk to a few runs (the shapes of tests/test_paper_studies.py)."""
    t2 = _data(PARTS / "table2.toml")["algorithms"]
    t2[0]["grid"]["row"] = t2[0]["grid"]["row"][4:6]
    t3 = _data(PARTS / "table3.toml")
    keep = {"Beale", "Michalewicz (5)"}
    t3_algos = [
        {**a, "problems": [p for p in a["problems"] if p in keep]}
        for a in t3["algorithms"]
        if keep & set(a["problems"])
    ]
    fig7 = _data(PARTS / "fig7.toml")["problems"]
    fig7[0]["grid"]["eps"], fig7[0]["grid"]["target"] = fig7[0]["grid"]["eps"][5:7], fig7[0]["grid"]["target"][:1]
    steps = _data(PARTS / "steps.toml")["algorithms"]
    steps[0]["grid"] = {"step": [0.5, 2.5]}
    steps[0]["spec"] = steps[0]["spec"].replace("max_iter=5000", "max_iter=400")
    puma = _data(PARTS / "compare_puma.toml")["problems"]
    puma[0]["grid"]["target"] = puma[0]["grid"]["target"][:1]
    return {
        "paper-table2": {"repetitions": 1, "algorithms": t2},
        "paper-table2-printed": {},
        "paper-table3": {
            "repetitions": 1,
            "problems": [p for p in t3["problems"] if p["label"] in keep],
            "algorithms": t3_algos,
            "stopping": {"max_iter": 300},
        },
        "paper-fig7": {"problems": fig7},
        "paper-table5": {"repetitions": 2},
        "paper-steps": {"repetitions": 1, "algorithms": steps},
        "paper-compare-hedar": {"repetitions": 1, "problems": _data(PARTS / "compare_hedar.toml")["problems"][:2]},
        "paper-compare-puma": {"problems": puma, "stopping": {"max_evals": 600}},
    }


def test_the_paper_runs_last_screen_explains_itself(tmp_path, monkeypatch, capsys):
    real = load_study(PAPER)
    overrides = _tiny_overrides()
    assert set(overrides) == {s.name for s in real.studies}
    parts = tuple(
        parse_study(Path(s.path).read_text(encoding="utf-8"), s.path, overrides=overrides[s.name]) for s in real.studies
    )
    tiny = Suite(name=real.name, path=real.path, text=real.text, data=real.data, studies=parts)
    monkeypatch.setattr(study_module, "load_study", lambda path, repetitions=None: tiny)
    monkeypatch.chdir(tmp_path)  # a store below the working directory is named relative to it, as results/ is
    assert main(["run", str(PAPER), "--executor", "serial", "--store", "paper.sqlite", "--no-progress"]) == 0
    out = capsys.readouterr().out.rstrip("\n").splitlines()
    assert [line for line in out if len(line) > 120] == []  # every table fits, or went to a file
    summary = out[out.index("## Summary") :]
    assert len(summary) <= 40
    screen = "\n".join(out[-40:])
    assert "## Summary" in screen and "studies/README.md" in screen and "docs/reproducing.md" in screen
    assert (ROOT / "studies" / "README.md").is_file() and (ROOT / "docs" / "reproducing.md").is_file()
    # figures come from this (tiny) run, not from the default run's numbers
    assert "Baselines   (not in the paper) Hedar nine solved: em-mdfp " in screen
    assert "em>bfgs 2/2," in screen or "em>bfgs 1/2," in screen or "em>bfgs 0/2," in screen
    assert "in 10/10 rows" in screen  # Table 2 from the paper's printed x(1): every row, as in the paper
    assert "from 2 runs" in screen  # Table 5: two runs here
    wide = [line.split("written to ")[1].rstrip(")") for line in out if "written to " in line]
    assert wide and all(Path(p).is_file() and Path(p).stat().st_size > 0 for p in wide)
    assert all(Path(p).parent == Path("paper-tables") for p in wide)
