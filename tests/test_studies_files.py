"""Study files: parsing, validation before any run, grids, run keys and seeds (issue 6)."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from optframe.seeding import seed_sequence
from optframe.studies import StudyError, expand, load_study, parse_study, run_study
from optframe.studies.runner import execute_run

import _study_problems as sp


@pytest.fixture(autouse=True)
def _no_test_plugins_left():
    """The test plugins (one of them ends its process) must not stay registered for other tests."""
    yield
    sp.unregister()


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(tmp_path, text) -> StudyError:
    path = write(tmp_path, text)
    with pytest.raises(StudyError) as info:
        load_study(path)
    assert str(path) in str(info.value)
    return info.value


def test_a_valid_study_loads_with_its_runs(tmp_path):
    study = load_study(write(tmp_path, sp.study_text()))
    assert study.name == "tiny" and study.seed == 11 and study.repetitions == 2
    assert [a.label for a in study.algorithms] == ["rs", "rs b=5", "rs b=50"]
    assert [a.spec for a in study.algorithms] == [
        "random_search(batch=20)",
        "random_search(batch=5)",
        "random_search(batch=50)",
    ]
    assert study.algorithms[1].tags == {"b": 5}
    assert study.n_runs == 3 * 2 * 2 == len(expand(study))
    assert study.targets == (0.1, 0.01)
    assert study.f_stars == {"sphere2": 0.0, "sphere3": 0.0}
    assert str(study.default_store) == "results/tiny.sqlite"


def test_stopping_overrides_algorithm_beats_problem_beats_study(tmp_path):
    algos = """
[[algorithms]]
label = "a"
spec = "random_search"
stopping = { max_evals = 50 }

[[algorithms]]
label = "b"
spec = "random_search"
"""
    study = load_study(write(tmp_path, sp.study_text(algorithms=algos, extra='start = "uniform"')))
    by = {(t.algorithm, t.problem): dict(t.stopping) for t in expand(study)}
    assert by["a", "sphere2"]["max_evals"] == 50 and by["a", "sphere3"]["max_evals"] == 50
    assert by["b", "sphere2"]["max_evals"] == 200 and by["b", "sphere3"]["max_evals"] == 300


def test_run_keys_and_seeds_are_stable(tmp_path):
    study = load_study(write(tmp_path, sp.study_text()))
    tasks = expand(study)
    keys = [t.key for t in tasks]
    assert len(set(keys)) == len(keys)
    assert ("tiny", "rs b=5", "sphere3", 1) in keys
    task = next(t for t in tasks if t.key == ("tiny", "rs", "sphere2", 0))
    rec = execute_run(task)
    assert rec["seed_key"] == ["tiny", "rs", "sphere2", 0] and "error_type" not in rec
    # the run's stream is SeedSequence(seed, key): the first batch of random search comes from it
    rng = np.random.default_rng(seed_sequence(11, ("tiny", "rs", "sphere2", 0)))
    first = -1 + 2 * rng.random((20, 2))
    values = ((first - 0.3) ** 2).sum(axis=1)
    assert rec["trace_f"][0] == values[0]  # the trace starts at the first evaluation
    in_first_batch = [f for n, f in zip(rec["trace_nfev"], rec["trace_f"], strict=True) if n <= 20]
    assert in_first_batch[-1] == values.min()
    again = execute_run(task)
    assert (again["x"], again["fun"], again["trace_f"]) == (rec["x"], rec["fun"], rec["trace_f"])


def test_uniform_start_is_shared_by_every_algorithm(tmp_path):
    study = load_study(write(tmp_path, sp.study_text(extra='start = "uniform"')))
    recs = [execute_run(t) for t in expand(study) if t.problem == "sphere2" and t.repetition == 1]
    starts = {tuple(r["x0"]) for r in recs}
    assert len(recs) == 3 and len(starts) == 1


def test_grid_values_fill_typed_stopping_and_tags(tmp_path):
    problems = """
[[problems]]
label = "sphere k={k}"
spec = "studytest:sphere(n=2)"
grid = { k = [1, 2], tol = [0.1] }
stopping = { target_gap = "{tol}" }
tags = { tolerance = "{tol}", note = "k is {k}" }
"""
    study = load_study(write(tmp_path, sp.study_text(problems=problems)))
    assert [p.label for p in study.problems] == ["sphere k=1", "sphere k=2"]
    assert study.problems[0].stopping == {"target_gap": 0.1}
    assert study.problems[1].tags == {"k": 2, "tol": 0.1, "tolerance": 0.1, "note": "k is 2"}


def test_spec_with_braces_is_literal_without_a_grid(tmp_path):
    problems = """
[[problems]]
label = "{weird}"
spec = "studytest:sphere(n=2)"
"""
    study = load_study(write(tmp_path, sp.study_text(problems=problems)))
    assert study.problems[0].label == "{weird}"


# ---------------------------------------------------------------------- malformed files
def test_bad_toml_is_reported_with_the_file(tmp_path):
    err = error_of(tmp_path, 'name = "x"\nseed = [\n')
    assert "invalid TOML" in str(err)


def test_missing_file():
    with pytest.raises(StudyError, match="no such study file"):
        load_study("/nonexistent/study.toml")


def test_unknown_keys_name_the_key_and_suggest(tmp_path):
    text = (
        sp.study_text()
        .replace("repetitions = 2", "repetitons = 2")
        .replace("[stopping]\nmax_evals", "[stopping]\nmax_evalz")
    )
    err = error_of(tmp_path, text)
    msg = str(err)
    assert "repetitons: unknown key 'repetitons'; did you mean 'repetitions'?" in msg
    assert "stopping.max_evalz: unknown stopping rule 'max_evalz'; did you mean 'max_evals'?" in msg
    assert len(err.problems) == 2


def test_bad_specs_and_unknown_problems_name_key_and_value(tmp_path):
    algos = """
[[algorithms]]
label = "bad range"
spec = "random_search(batch=0)"

[[algorithms]]
label = "unparsable"
spec = "random_search(batch=(1"

[[algorithms]]
label = "unknown"
spec = "no_such_algorithm"
"""
    problems = """
[[problems]]
spec = "no_such:problem"

[[problems]]
label = "bad parameter"
spec = "studytest:sphere(m=3)"
"""
    err = error_of(tmp_path, sp.study_text(algorithms=algos, problems=problems))
    keys = [k for k, _ in err.problems]
    assert keys == [
        "algorithms[0].spec",
        "algorithms[1].spec",
        "algorithms[2].spec",
        "problems[0].spec",
        "problems[1].spec",
    ]
    msg = str(err)
    assert "'random_search(batch=0)'" in msg and "batch" in msg
    assert "unbalanced '('" in msg
    assert "unknown algorithm 'no_such_algorithm'" in msg
    assert "unknown problem 'no_such:problem'" in msg
    assert "unknown parameter 'm'" in msg


@pytest.mark.parametrize(
    "line, key, words",
    [
        ("seed = -1", "seed", "integer >= 0"),
        ("repetitions = 0", "repetitions", "integer >= 1"),
        ("repetitions = 1.5", "repetitions", "integer >= 1"),
        ("targets = [0.1, -1]", "targets[1]", "positive number"),
        ("targets = []", "targets", "non-empty list"),
        ('start = "random"', "start", "'none', 'uniform'"),
        ('nonfinite = "ignore"', "nonfinite", "'stop', 'inf'"),
        ('plugins = ["./missing_plugin.py"]', "plugins", "not found"),
        ('plugins = ["no_such_module_xyz"]', "plugins", "cannot import"),
    ],
)
def test_bad_top_level_values(tmp_path, line, key, words):
    text = sp.study_text()
    field = line.split(" = ")[0]
    lines = [ln for ln in text.splitlines() if not ln.startswith(field + " =")]
    lines.insert(1, line)
    err = error_of(tmp_path, "\n".join(lines))
    assert any(k == key and words in m for k, m in err.problems), err.problems


@pytest.mark.parametrize(
    "stopping, key, words",
    [
        ("max_evals = 0", "stopping.max_evals", "integer >= 1"),
        ("max_time = -1", "stopping.max_time", "positive"),
        ('target = "low"', "stopping.target", "number"),
        ("target = 0.0\ntarget_gap = 1e-3", "stopping", "not both"),
    ],
)
def test_bad_stopping_rules(tmp_path, stopping, key, words):
    err = error_of(tmp_path, sp.study_text(stopping=stopping))
    assert any(k == key and words in m for k, m in err.problems), err.problems


def test_missing_name_and_lists(tmp_path):
    err = error_of(tmp_path, "seed = 1\n")
    keys = {k for k, _ in err.problems}
    assert keys == {"name", "algorithms", "problems"}


def test_duplicate_labels_and_bad_grid_placeholders(tmp_path):
    algos = """
[[algorithms]]
label = "same"
spec = "random_search"

[[algorithms]]
label = "same"
spec = "random_search(batch=3)"

[[algorithms]]
label = "g {nope}"
spec = "random_search(batch={b})"
grid = { b = [1, 2] }
"""
    err = error_of(tmp_path, sp.study_text(algorithms=algos))
    msg = str(err)
    assert "'same' is used twice" in msg
    assert "bad placeholder 'nope'" in msg


def test_target_gap_needs_a_known_optimum(tmp_path):
    plugin = tmp_path / "nostar.py"
    plugin.write_text(
        textwrap.dedent("""
        import optframe
        from optframe.registry import problems
        class NoStar(optframe.Problem):
            def __init__(self):
                super().__init__(-1.0, 1.0, n=2, name="nostar")
            def _evaluate(self, X):
                return (X ** 2).sum(axis=1)
        if "studytest:nostar" not in problems:
            optframe.register_problem("studytest:nostar", NoStar)
    """)
    )
    problems = """
[[problems]]
spec = "studytest:nostar"
"""
    text = sp.study_text(problems=problems, stopping="max_evals = 100\ntarget_gap = 1e-3")
    text = text.replace("plugins = [", "plugins = ['nostar.py', ")
    err = error_of(tmp_path, text)
    assert "no known f*" in str(err)


def test_nothing_runs_when_the_study_is_invalid(tmp_path):
    text = sp.study_text().replace('spec = "random_search(batch=20)"', 'spec = "random_search(batch=-2)"')
    path = write(tmp_path, text)
    store = tmp_path / "store.sqlite"
    with pytest.raises(StudyError):
        run_study(path, executor="serial", store=store)
    assert not store.exists()


def test_parse_study_from_text():
    study = parse_study(sp.study_text(name="from-text"), "<memory>")
    assert study.name == "from-text" and study.path == "<memory>"
    assert len(study.hash) == 64
    # formatting and comments do not change the hash; content does
    assert parse_study("# a comment\n" + sp.study_text(name="from-text")).hash == study.hash
    assert parse_study(sp.study_text(name="from-text", repetitions=3)).hash != study.hash


def test_a_problem_may_fix_the_start_point(tmp_path):
    problems = """
[[problems]]
label = "fixed start"
spec = "studytest:sphere(n=2)"
x0 = [0.9, -0.9]

[[problems]]
label = "fixed population"
spec = "studytest:sphere(n=2)"
x0 = [[0.9, -0.9], [0.1, 0.2]]
"""
    study = load_study(write(tmp_path, sp.study_text(problems=problems, extra='start = "uniform"')))
    assert study.problems[0].x0 == (0.9, -0.9) and study.problems[1].x0 == ((0.9, -0.9), (0.1, 0.2))
    recs = [execute_run(t) for t in expand(study) if t.repetition == 0 and t.algorithm == "rs"]
    assert recs[0]["x0"] == [0.9, -0.9] and recs[1]["x0"] == [[0.9, -0.9], [0.1, 0.2]]
    assert recs[0]["trace_f"][0] == pytest.approx(0.6**2 + 1.2**2)  # the start is evaluated first
    bad = problems.replace("x0 = [0.9, -0.9]", "x0 = [2.0, 0.0]").replace("[[0.9, -0.9], [0.1, 0.2]]", '"middle"')
    err = error_of(tmp_path, sp.study_text(problems=bad))
    assert [k for k, _ in err.problems] == ["problems[1].x0", "problems[0].x0"]
    assert "outside the bounds" in str(err) and "must be a point" in str(err)


def test_a_grid_list_gives_exactly_its_points(tmp_path):
    problems = """
[[problems]]
label = "sphere k={k}"
spec = "studytest:sphere(n=2)"
grid = [{ k = 1, tol = 0.1 }, { k = 3, tol = 1e-3 }]
stopping = { target_gap = "{tol}" }
"""
    study = load_study(write(tmp_path, sp.study_text(problems=problems)))
    assert [(p.label, p.stopping["target_gap"], p.tags) for p in study.problems] == [
        ("sphere k=1", 0.1, {"k": 1, "tol": 0.1}),
        ("sphere k=3", 1e-3, {"k": 3, "tol": 1e-3}),
    ]
    bad = problems.replace("{ k = 3, tol = 1e-3 }", "{ k = 3 }").replace('"{tol}"', '"{tolerance}"')
    err = error_of(tmp_path, sp.study_text(problems=bad))
    assert [k for k, _ in err.problems][0] == "problems[0].grid"
    # one message per faulty placeholder, no follow-on noise
    assert sum("bad placeholder 'tolerance'" in m for _, m in err.problems) == 2 and len(err.problems) == 3
