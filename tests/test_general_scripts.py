"""The issue-12 scripts in studies/scripts/ (general_walltime.py, general_blackbox.py) run: a smoke test
on tiny budgets, and the black-box problem list is the 63 Hedar problems it documents."""

from __future__ import annotations

from pathlib import Path

import pytest

import optframe

from support import load_script

STUDIES = Path(__file__).resolve().parents[1] / "studies" / "scripts"


def test_the_blackbox_check_covers_the_hedar_suite_as_plain_callables():
    blackbox = load_script(STUDIES / "general_blackbox.py")
    specs = blackbox.problem_specs()
    assert len(specs) == len(set(specs)) == 63
    families = {optframe.make_problem(s).name.split("(")[0] for s in specs}
    assert len(families) == 33  # every function of the suite
    record = blackbox.run_one(("hedar:booth", "auto", 300, 0))
    assert record == {"spec": "hedar:booth", "method": "auto", "budget": 300, "seed": 0, "solved": True}


def test_the_walltime_comparison_times_every_method_on_every_function():
    pytest.importorskip("cocoex")
    walltime = load_script(STUDIES / "general_walltime.py")
    times = walltime.wall_times(60, [2], seed=0)
    assert set(times) == set(walltime.METHODS)
    assert all(len(ts) == 24 and all(t > 0 for t in ts) for ts in times.values())
