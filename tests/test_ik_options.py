"""IKOptions (issue 22, item 4): one object for the options of solve_ik, solve_ik_batch, the CLI
and the ``ik:`` family, with the defaults and the checks in one place.
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from optframe.ik import FAMILY, FAMILY_OPTIONS, IKOptions, get_robot, ik_urdf, make_target, solve_ik, solve_ik_batch
from optframe.ik.cli import add_arguments, options_of
from optframe.ik.cli import main as ik_main
from optframe.ik.options import DEFAULT_OPTIONS, PROBLEM_OPTIONS
from optframe.registry import make_problem

FIELDS = [f.name for f in dataclasses.fields(IKOptions)]
#: solve_ik's arguments that are not options: what to solve, and the two per-call ones.
CALL_ARGUMENTS = {"arm", "target", "seed", "x0", "options"}
JOINTS_DEG = [15, 25, 35, 45, 55, 65]


def pose() -> np.ndarray:
    return get_robot("puma560").fk(np.radians(JOINTS_DEG))


def defaults_of(function) -> dict:
    return {
        name: p.default
        for name, p in inspect.signature(function).parameters.items()
        if name not in CALL_ARGUMENTS and p.default is not inspect.Parameter.empty
    }


def test_the_fields_are_solve_ik_keywords_with_the_same_defaults():
    signature = defaults_of(solve_ik)
    assert sorted(signature) == sorted(FIELDS)
    assert signature == {name: getattr(IKOptions(), name) for name in FIELDS}


def test_the_public_defaults_are_unchanged():
    # solve_ik's signature reads its defaults from IKOptions: pin the values users rely on.
    assert defaults_of(solve_ik) == {
        "method": "auto",
        "tol_pos": 1e-6,
        "tol_rot": 1e-6,
        "restarts": None,
        "all_solutions": False,
        "release_limits": False,
        "max_time": None,
        "max_evals": 20_000,
        "orientation": "frame",
        "position": "squared",
        "w_rot": 1.0,
        "position_only": False,
    }


def test_the_fast_path_compares_every_option_but_the_limits_it_takes_either_way():
    from optframe.ik.solve import _FAST_DEFAULTS, _FAST_NAMES

    assert sorted(_FAST_NAMES + ("release_limits",)) == sorted(FIELDS)
    assert _FAST_DEFAULTS[0] + _FAST_DEFAULTS[1] == tuple(getattr(DEFAULT_OPTIONS, name) for name in _FAST_NAMES)


def test_the_batch_keywords_are_fields_with_the_same_defaults():
    batch = defaults_of(solve_ik_batch)
    assert set(batch) == {"tol_pos", "tol_rot", "restarts", "release_limits", "position_only"}
    assert batch == {name: getattr(DEFAULT_OPTIONS, name) for name in batch}


def test_the_cli_defaults_are_the_options_defaults():
    import argparse

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert options_of(parser.parse_args(["puma560"])) == IKOptions()


def test_the_family_defaults_are_the_options_defaults_but_the_paper_orientation():
    assert FAMILY_OPTIONS == dataclasses.replace(IKOptions(), orientation="paper")
    for factory in (FAMILY["puma560"], ik_urdf):
        parameters = inspect.signature(factory).parameters
        assert {k: parameters[k].default for k in PROBLEM_OPTIONS} == {
            k: getattr(FAMILY_OPTIONS, k) for k in PROBLEM_OPTIONS
        }
    problem = make_problem("ik:puma560(tol_pos=1e-4, position='norm')")
    assert (problem.orientation_mode, problem.position_mode, problem.tol_pos) == ("paper", "norm", 1e-4)


@pytest.mark.parametrize(
    "name, value, message",
    [
        ("tol_pos", -1.0, "tol_pos must be a finite positive number (m), got -1.0"),
        ("tol_rot", 4.0, "tol_rot must be at most 3.14159 rad, got 4.0"),
        ("restarts", 0, "restarts must be a whole number from 1 to 1e+06, got 0"),
        ("max_evals", 1.5, "max_evals must be a whole number from 1 to 1e+09, got 1.5"),
        ("max_time", math.nan, "max_time must be a finite positive number (s), got nan"),
        ("orientation", "euler", "orientation must be 'paper' or 'frame', got 'euler'"),
        ("position", "cubed", "position must be 'squared' or 'norm', got 'cubed'"),
        ("w_rot", -2.0, "w_rot must be a finite non-negative weight, got -2.0"),
    ],
)
def test_a_bad_option_is_named_where_it_is_made(name, value, message):
    with pytest.raises(ValueError) as info:
        IKOptions(**{name: value})
    assert str(info.value).startswith(message)
    with pytest.raises(ValueError, match=name):  # the keyword path says the same
        solve_ik("puma560", pose(), seed=0, **{name: value})


def test_checked_values_are_stored_and_the_object_is_frozen():
    options = IKOptions(tol_pos=1, restarts=np.int64(5), release_limits=1)
    assert (type(options.tol_pos), type(options.restarts), options.release_limits) == (float, int, True)
    assert IKOptions(position_only=True, tol_rot=-1.0).judged_tol_rot == math.inf  # ignored, as documented
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.tol_pos = 1e-3  # type: ignore[misc]
    assert (IKOptions().runs, IKOptions(method="lm").runs, IKOptions(restarts=7).runs) == (400, 20, 7)


def test_options_and_a_changed_keyword_together_are_refused():
    with pytest.raises(ValueError, match=r"give restarts in options or as a keyword, not both \(got restarts=5"):
        solve_ik("puma560", pose(), seed=0, restarts=5, options=IKOptions(restarts=3))
    with pytest.raises(ValueError, match="give tol_pos in options or as a keyword"):
        solve_ik_batch("puma560", pose()[None], tol_pos=1e-3, options=IKOptions())
    with pytest.raises(TypeError, match="options must be an IKOptions, got dict"):
        solve_ik("puma560", pose(), options={"restarts": 3})


@pytest.mark.parametrize(
    "keywords",
    [
        {},
        {"restarts": 3, "tol_pos": 1e-5},
        {"release_limits": True},
        {"position_only": True, "tol_rot": -1.0},
        {"method": "lm", "restarts": 2, "orientation": "paper", "max_evals": 300},
        {"all_solutions": True, "release_limits": True},
    ],
)
def test_options_give_what_the_same_keywords_give(keywords):
    for target in (pose(), make_target(pose())):
        by_keywords = solve_ik("puma560", target, seed=4, **keywords)
        by_options = solve_ik("puma560", target, seed=4, options=IKOptions(**keywords))
        assert by_options.message == by_keywords.message
        assert (by_options.starts, by_options.evaluations) == (by_keywords.starts, by_keywords.evaluations)
        assert [s.q.tolist() for s in by_options.solutions] == [s.q.tolist() for s in by_keywords.solutions]


def test_one_pose_gives_the_same_answer_alone_in_a_batch_and_from_the_cli():
    options = IKOptions(restarts=50, tol_pos=1e-7, release_limits=True)
    batch = solve_ik_batch("puma560", pose()[None], seed=np.random.SeedSequence(11), options=options)
    # The batch gives each target one word of its SeedSequence: that word seeds the single solve.
    word = int(np.random.SeedSequence(11).generate_state(1, dtype=np.uint64)[0])
    single = solve_ik("puma560", pose(), seed=word, options=options)
    assert batch.success[0] and single.success
    assert batch.q[0].tolist() == single.q.tolist()
    assert (batch.starts[0], batch.iterations[0]) == (single.starts, single.iterations)
    assert (batch.position_error[0], batch.rotation_error[0]) == (single.position_error, single.rotation_error)

    argv = ["puma560", "--from-joints", *map(str, JOINTS_DEG), "--seed", "3", "--restarts", "50"]
    argv += ["--tol-pos", "1e-7", "--release-limits", "--json"]
    out = io.StringIO()
    with redirect_stdout(out):
        assert ik_main(argv) == 0
    printed = json.loads(out.getvalue())
    target = make_target(joints=np.radians(JOINTS_DEG), arm=get_robot("puma560"))
    direct = solve_ik("puma560", target, seed=3, options=options)
    assert printed["q_deg"] == direct.q_deg.tolist() and printed["starts"] == direct.starts


def test_a_batch_refuses_what_only_one_target_can_do():
    for options in (IKOptions(method="lm"), IKOptions(all_solutions=True), IKOptions(max_time=1.0)):
        with pytest.raises(ValueError, match="many targets"):
            solve_ik_batch("puma560", pose()[None], seed=0, options=options)
    with pytest.raises(ValueError, match="without all_solutions, x0 or max_time"):
        solve_ik("puma560", pose()[None], seed=0, x0=np.zeros(6))
