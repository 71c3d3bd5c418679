"""The command line is a thin shell: list, solve, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

from optframe.cli import main


def test_list_algorithms_shows_parameters_and_defaults(capsys):
    assert main(["list", "algorithms"]) == 0
    out = capsys.readouterr().out
    assert "random_search  [global]  Pure random search" in out
    assert "batch: int = 100  points sampled" in out


def test_list_json(capsys):
    assert main(["list", "algorithms", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert any(r["name"] == "random_search" for r in rows)


def test_solve_json(capsys, tmp_path):
    from optframe.registry import problems

    class_name = "cli_quad"
    import numpy as np

    import optframe

    class Quad(optframe.Problem):
        def __init__(self, n: int = 2):
            super().__init__(-1, 1, n=n, name=f"quad({n})", f_star=0.0)

        def _evaluate(self, X):
            return (X**2).sum(axis=1)

    optframe.register_problem(class_name, Quad)
    try:
        assert main(["solve", "cli_quad(n=3)", "--seed", "1", "--max-evals", "200", "--json"]) == 0
    finally:
        problems.remove(class_name)
    d = json.loads(capsys.readouterr().out)
    assert d["nfev"] == 200 and len(d["x"]) == 3 and d["stop_reason"] == "budget"
    assert np.isfinite(d["fun"])


def test_errors_are_one_line(capsys):
    assert main(["solve", "nope(n=2)"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("optframe: error: unknown problem 'nope'") and "\n" not in err
    assert main(["solve", "x", "--method", "random_search(("]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_console_script_is_installed():
    out = subprocess.run([sys.executable, "-m", "optframe.cli", "list", "algorithms"], capture_output=True, text=True)
    assert out.returncode == 0 and "random_search" in out.stdout
