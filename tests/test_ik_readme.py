"""The README's "Your own robot" example runs as written: its Python block, then its command."""

from __future__ import annotations

import pathlib
import re
import shlex

import pytest

from optframe.ik.cli import main as ik_main

pytest.importorskip("yourdfpy", reason="URDF support is the optional extra optframe[urdf]")

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def _section() -> str:
    text = README.read_text()
    start = text.index("### Your own robot")
    return text[start : text.index("\n## ", start)]


def test_your_own_robot_example_runs(tmp_path, monkeypatch, capsys):
    section = _section()
    code = re.findall(r"```python\n(.+?)\n```", section, flags=re.S)
    command = re.findall(r"```sh\n(.+?)\n```", section, flags=re.S)
    assert len(code) == 1 and len(command) == 1
    monkeypatch.chdir(tmp_path)
    exec(compile(code[0], "README: Your own robot", "exec"), {})
    out = capsys.readouterr().out
    assert "<Arm 'my_arm' RRR urdf> ('yaw', 'shoulder', 'elbow')" in out
    rows = [line for line in out.splitlines() if line.endswith(" m")]
    assert len(rows) >= 2 and all(float(r.split()[-2]) <= 1e-6 for r in rows)  # several elbow/turret branches
    argv = shlex.split(command[0])
    assert argv[:2] == ["optframe", "ik"]
    assert ik_main(argv[2:]) == 0
    assert "success" in capsys.readouterr().out
