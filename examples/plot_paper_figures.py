"""
The paper's Figs. 7-11, drawn by the study code from small runs
===============================================================

The paper's Fig. 7 plots the mean time of EM-MDFP's solved runs against the precision
epsilon = 10^-k (k = 1..8) on the PUMA 560, and Figs. 8-11 its error against MDFP's iterations for
the step sizes lambda = 0.01, 0.1, 0.5 and 1.2 ("the MDFP do not converge" for lambda > 2). The
study files ``studies/paper/fig7.toml`` and ``studies/paper/steps.toml`` reproduce them; here
both run in a small version (two of the ten Fig. 7 targets; three runs per step size, the median
drawn, MDFP capped at 1,000 steps) through the same runner, store and plotting code as
``optframe study report studies/paper.toml --plots DIR``. The full-size results, beside the
paper's, are on the page "Reproducing the paper".
"""
# ruff: noqa: D400 (sphinx-gallery: the first line is the example's title, underlined)

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from optframe.studies import parse_study, run_study
from optframe.studies.plots import plot_precision_time, plot_step_sizes
from optframe.studies.reports import load_runs, load_traces
from optframe.studies.study import tomllib

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
parts = next(p / "studies" / "paper" for p in (here, *here.parents) if (p / "studies" / "paper").is_dir())


def small(name, shrink):
    """The study file ``name`` with some of its top-level keys replaced by ``shrink(data)``."""
    text = (parts / name).read_text(encoding="utf-8")
    return parse_study(text, str(parts / name), overrides=shrink(tomllib.loads(text)))


def fig7(data):
    problems = data["problems"]
    problems[0]["grid"]["target"] = problems[0]["grid"]["target"][:2]
    return {"problems": problems}


def steps(data):
    algorithms = data["algorithms"]
    algorithms[0]["grid"] = {"step": [0.01, 0.1, 0.5, 1.2, 2.5]}
    algorithms[0]["spec"] = algorithms[0]["spec"].replace("max_iter=5000", "max_iter=1000")
    return {"algorithms": algorithms, "repetitions": 3}


folder = Path(tempfile.mkdtemp())
pictures = []
TITLES = {
    "paper-fig7": "Fig. 7 (small): time and success per epsilon = 10^-k, 2 targets",
    "paper-steps": "Figs. 8-11 (small): error against MDFP steps, 3 runs per lambda",
}
for study, draw in ((small("fig7.toml", fig7), "precision"), (small("steps.toml", steps), "steps")):
    store = folder / f"{study.name}.sqlite"
    print(run_study(study, executor="serial", store=store, progress=False))
    runs, traces = load_runs(store), load_traces(store)
    path = folder / f"{study.name}.png"
    ok = plot_precision_time(runs, path) if draw == "precision" else plot_step_sizes(runs, traces, path)
    assert ok, f"nothing to plot for {study.name}"
    pictures.append((TITLES[study.name], path))

for description, path in pictures:
    image = plt.imread(path)
    fig, ax = plt.subplots(figsize=(image.shape[1] / 100, image.shape[0] / 100))
    ax.imshow(image)
    ax.set_axis_off()
    ax.set_title(description, fontsize=8)
    fig.tight_layout()
