"""The study files in studies/ stay valid, and a tiny version of every part of the paper's
reproduction (studies/paper.toml) runs and reports its tables, so the files cannot rot."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from optframe.studies import Suite, load_study, parse_study, run_study
from optframe.studies.cli import main
from optframe.studies.reports import report
from optframe.studies.study import tomllib

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
PARTS = STUDIES / "paper"
FILES = sorted(STUDIES.glob("*.toml")) + sorted(PARTS.glob("*.toml"))


@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(STUDIES)) for p in FILES])
def test_every_study_file_is_valid(path, capsys):
    assert main(["check", str(path)]) == 0
    assert "is valid" in capsys.readouterr().out


def test_the_suite_includes_every_part_once():
    suite = load_study(STUDIES / "paper.toml")
    assert isinstance(suite, Suite) and suite.name == "paper"
    assert sorted(Path(s.path).resolve() for s in suite.studies) == sorted(p.resolve() for p in PARTS.glob("*.toml"))
    assert all(s.name.startswith("paper-") for s in suite.studies)
    assert all(s.report.printed for s in suite.studies)  # every part prints its table after `study run`


def test_the_command_line_checks_the_suite():
    exe = shutil.which("optframe", path=str(Path(sys.executable).parent)) or "optframe"
    out = subprocess.run(
        [exe, "study", "check", "studies/paper.toml"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "suite 'paper' is valid: 8 studies" in out.stdout


def test_the_fig7_targets_are_the_documented_random_configurations():
    from optframe.ik import get_robot

    arm = get_robot("puma560")
    expected = np.round(arm.lower + np.random.default_rng(7).random((10, 6)) * (arm.upper - arm.lower), 4)
    for name in ("fig7.toml", "compare_puma.toml"):
        grid = _data(PARTS / name)["problems"][0]["grid"]["target"]
        joints = np.array([json.loads(t["joints"]) for t in grid])
        assert np.array_equal(joints, expected), name
        assert ((joints >= arm.lower) & (joints <= arm.upper)).all()


# ---------------------------------------------------------------------- tiny versions of the parts
def _data(path: Path) -> dict[str, Any]:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def _tiny(name: str, tmp_path: Path, **overrides: Any) -> tuple[Any, Any]:
    """Run the part ``name`` with top-level keys replaced (serial, a temporary store) and report it."""
    path = PARTS / name
    study = parse_study(path.read_text(encoding="utf-8"), str(path), overrides=overrides)
    store = tmp_path / f"{study.name}.sqlite"
    outcome = run_study(study, executor="serial", store=store)
    assert outcome.failed_total == 0
    rep = report(store, study=study.name)
    text = rep.printed_markdown()
    assert f"## Study `{study.name}`" in text
    return rep, {t.spec.name: t for t in rep.custom[study.name]}


def _table(tables: dict[str, Any], name: str, part: int = 0) -> Any:
    return tables[name].parts[part][1]


def test_table2_printed_points_give_the_papers_step_counts(tmp_path):
    _, tables = _tiny("table2_printed.toml", tmp_path)
    df = _table(tables, "table2-printed")
    assert list(df["lambda"]) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert list(df["steps"]) == list(df["steps (paper)"]) == [130, 70, 42, 28, 24, 18, 15, 12, 9, 5]
    assert (df["final f"] < 1e-12).all()


def test_table2_tiny(tmp_path):
    algos = _data(PARTS / "table2.toml")["algorithms"]
    algos[0]["grid"]["row"] = algos[0]["grid"]["row"][4:6]  # lambda = 0.5, 0.6
    _, tables = _tiny("table2.toml", tmp_path, repetitions=2, algorithms=algos)
    df = _table(tables, "table2")
    assert list(df["lambda"]) == [0.5, 0.6] and list(df["solved"]) == ["2/2", "2/2"]
    assert list(df["steps (paper)"]) == [24, 18] and (df["steps mean"] > 10).all()


def test_table3_tiny(tmp_path):
    data = _data(PARTS / "table3.toml")
    keep = {"Beale", "Michalewicz (2)"}
    problems = [p for p in data["problems"] if p["label"] in keep]
    algos = []
    for a in data["algorithms"]:
        if keep & set(a["problems"]):
            algos.append({**a, "problems": [p for p in a["problems"] if p in keep]})
    _, tables = _tiny("table3.toml", tmp_path, repetitions=1, problems=problems, algorithms=algos)
    df = _table(tables, "table3")
    assert list(df["problem"]) == ["Beale", "Michalewicz (2)"]
    assert list(df["steps (paper)"]) == [52, 289] and list(df["EM mean (paper)"]) == [0.0650, -1.7571]
    assert df["f*"].iloc[1] == pytest.approx(-1.8013034)
    assert set(df.columns) >= {"EM best", "EM mean", "final f mean", "steps mean", "steps median", "solved"}


def test_fig7_tiny(tmp_path):
    problems = _data(PARTS / "fig7.toml")["problems"]
    grid = problems[0]["grid"]
    grid["eps"], grid["target"] = grid["eps"][:2], grid["target"][:1]
    rep, tables = _tiny("fig7.toml", tmp_path, problems=problems)
    df = _table(tables, "fig7")
    assert list(df["k"]) == [1, 2] and list(df["epsilon"]) == [0.1, 0.01]
    for column in ("e <= eps (paper)", "judge at eps"):
        assert all(v in ("0/1", "1/1") for v in df[column])
    assert (df["pos err median (m)"] >= 0).all() and (df["angle median (deg)"] >= 0).all()


def test_table5_tiny_row_5_is_no_solution(tmp_path):
    _, tables = _tiny("table5.toml", tmp_path, repetitions=2)
    table = tables["table5"]
    assert len(table.parts) == 2
    found, refs = table.parts[0][1], table.parts[1][1]
    assert len(found) >= 1 and (found["pos err (m)"] <= 1e-6).all()  # judged solutions only
    assert list(refs["ref"]) == list(range(1, 9))
    row5 = refs.iloc[4]
    assert row5["within 0.2"] == "no" and row5["pos err (m)"] > 1e-3 and row5["angle (deg)"] > 2
    others = refs.drop(index=4)
    assert (others["pos err (m)"] < 1e-4).all() and (others["angle (deg)"] < 0.2).all()
    assert set(refs["judge"]) == {"0/1"}  # the printed rows are 4-decimal approximations, not exact


def test_steps_tiny(tmp_path):
    algos = _data(PARTS / "steps.toml")["algorithms"]
    algos[0]["grid"] = {"step": [0.5, 2.5]}
    algos[0]["spec"] = algos[0]["spec"].replace("max_iter=5000", "max_iter=400")
    rep, tables = _tiny("steps.toml", tmp_path, repetitions=1, algorithms=algos)
    df = _table(tables, "steps")
    assert list(df["step"]) == [0.5, 2.5]
    assert df.set_index("step").loc[2.5, "MDFP converged (||g|| < 1e-6)"] == "0/1"  # lambda > 2 does not converge


def test_compare_hedar_tiny(tmp_path):
    data = _data(PARTS / "compare_hedar.toml")
    _, tables = _tiny("compare_hedar.toml", tmp_path, repetitions=1, problems=data["problems"][:2])
    labels = [a["label"] for a in data["algorithms"]]
    assert labels == ["em-mdfp", "em>bfgs", "em>dfp", "em>ccd", "em>lm", "dfp", "bfgs", "ccd"]
    assert list(_table(tables, "overview")["algorithm"]) == labels
    solved = _table(tables, "solved")
    assert list(solved.columns) == ["problem", *labels] and list(solved["problem"]) == ["Beale", "Hump"]


def test_compare_puma_tiny(tmp_path):
    problems = _data(PARTS / "compare_puma.toml")["problems"]
    problems[0]["grid"]["target"] = problems[0]["grid"]["target"][:1]
    _, tables = _tiny("compare_puma.toml", tmp_path, problems=problems, stopping={"max_evals": 600})
    df = _table(tables, "overview")
    assert list(df["objective"].unique()) == ["paper", "frame"] and len(df) == 16
    assert (df["nfev mean"] <= 600).all()


def test_ik_run_metrics_hold_the_true_errors():
    import optframe

    p = optframe.make_problem("ik:puma560(release_limits=True)")
    exact = np.radians([15.0, 25.0, 35.0, 45.0, 55.0, 65.0])
    m = p.run_metrics(exact)
    assert set(m) == {
        "position_error",
        "angle_error",
        "angle_error_deg",
        "inside_limits",
        "within_arm_limits",
        "paper_e",
    }
    assert m["position_error"] < 1e-12 and m["angle_error"] < 1e-12 and m["inside_limits"] and m["within_arm_limits"]
    q = exact + np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # turn the last joint by 1 deg
    m = p.run_metrics(q)
    assert m["angle_error_deg"] == pytest.approx(1.0) and m["position_error"] < 1e-12
    err = p.errors(q)
    assert (m["position_error"], m["angle_error"]) == (err.position, err.rotation)
    assert m["paper_e"] == pytest.approx(float(p.evaluate(q)))  # zero position error: both forms agree
    outside = exact.copy()
    outside[1] = np.radians(90.0)  # joint 2 beyond its 45 deg limit: inside the released box only
    m = p.run_metrics(outside)
    assert m["inside_limits"] and not m["within_arm_limits"]
