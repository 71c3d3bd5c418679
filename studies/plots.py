"""Study plots as PNG files (matplotlib's object API on the Agg canvas: no pyplot, no display).

``<study>_convergence.png``
    per problem, the median and inter-quartile band over runs of the best-so-far ``f - f*``
    against function evaluations, one line per algorithm (log-log); not drawn for more than
    100 problems.
``<study>_ecdf.png``
    COCO's runtime ECDF: for each algorithm, the fraction of (problem, target) pairs reached
    within a budget of ``evaluations / dimension``. The runtimes of each pair are bootstrapped
    with COCO's simulated restarts (:func:`simulated_runtimes`, 100 per pair, a fixed seed), so
    a run that missed the target counts as the restart it would have needed and the curves agree
    with ERT; a cross marks the largest budget a single run used.
``<study>_ecdf_<n>d.png``
    for a suite study (runs tagged with a function ``group``, as a ``suite`` problem entry tags
    BBOB runs): the same ECDF per dimension, one panel for all functions and one per group.
``<study>_precision_time.png``
    the paper's Fig. 7: mean time and success rate against ``k`` for runs whose tolerance is
    ``10^-k`` (the run's ``tolerance`` tag, else its ``stopping.target_gap``).
``<study>_step_sizes.png``
    the paper's Figs. 8-11: per problem, the median error ``f - f*`` against the iterations of
    the run's last stage (MDFP: one evaluation per step, so step ``k`` is the stage's evaluation
    ``k + 1``; step 0 is its start point, carrying what earlier stages found), one line per step
    size (the run's ``step`` tag, else the ``step`` parameter in its algorithm spec).

The last two are written only when the study's runs carry tolerances or step sizes.
"""

from __future__ import annotations

import math
import re
import zlib
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .metrics import GROUP, first_hits
from .store import KEY, ReportError

_FLOOR = 1e-16  # errors below this are drawn at it (log axes cannot show 0)
_COLS = 3
_DASHES = ("-", "--", "-.", ":")  # after every 10 colours the next line style, so no two lines look alike
_MAX_PANELS = 100  # more problems than this: no convergence plot (one panel per problem)
_LEGEND_INSIDE = 8  # more algorithms than this: the ECDF's legend goes beside the axes, off the curves


def _style(i: int) -> dict[str, str]:
    """The i-th algorithm's colour and line style: matplotlib's 10 colours, then again dashed, ..."""
    return {"color": f"C{i % 10}", "linestyle": _DASHES[(i // 10) % len(_DASHES)]}


def _figure(n_panels: int = 1, width: float = 4.8, height: float = 3.6) -> tuple[Any, list[Any]]:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise ReportError("plots need matplotlib: pip install 'optframe[plot]'") from None
    cols = min(_COLS, n_panels)
    rows = math.ceil(n_panels / cols)
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(n_panels)]
    return fig, axes


def write_plots(
    runs: pd.DataFrame, traces: pd.DataFrame, targets: dict[str, tuple[float, ...]], folder: Path
) -> list[Path]:
    """Every applicable plot of every study in ``runs``; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for study, t in targets.items():
        r = runs[(runs["study"] == study) & ~runs["failed"]]
        tr = traces[traces["study"] == study]
        if r.empty:
            continue
        safe = re.sub(r"[^\w.\-]+", "_", study)
        draws: tuple[tuple[str, Callable[[Path], bool]], ...] = (
            ("convergence", partial(plot_convergence, r, tr)),
            ("ecdf", partial(plot_ecdf, r, tr, t)),
            ("precision_time", partial(plot_precision_time, r)),
            ("step_sizes", partial(plot_step_sizes, r, tr)),
        )
        for name, draw in draws:
            if name == "convergence" and r["problem"].nunique() > _MAX_PANELS:
                continue  # a suite's hundreds of problems: the ECDFs summarise them instead
            path = folder / f"{safe}_{name}.png"
            if draw(path):
                written.append(path)
        written.extend(plot_ecdf_groups(r, tr, t, folder, safe))
    return written


# ---------------------------------------------------------------------- curves
def _curves(runs: pd.DataFrame, traces: pd.DataFrame, grid: np.ndarray, ref: float) -> np.ndarray:
    """Best-so-far ``f - ref`` at each grid budget, one row per run (NaN before its first evaluation)."""
    traces = traces[
        traces["problem"].isin(runs["problem"].unique()) & traces["algorithm"].isin(runs["algorithm"].unique())
    ]
    by_run = {k: g for k, g in traces.groupby(KEY, sort=False)}
    out = np.full((len(runs), grid.size), np.nan)
    for i, row in enumerate(runs[KEY].itertuples(index=False, name=None)):
        tr = by_run.get(row)
        if tr is None:
            continue
        nfev, best = tr["nfev"].to_numpy(float), tr["best_f"].to_numpy(float)
        idx = np.searchsorted(nfev, grid, side="right") - 1
        vals = np.where(idx >= 0, best[np.maximum(idx, 0)], np.nan)
        out[i] = np.maximum(vals - ref, _FLOOR)
    # an algorithm's curve ends with its longest run (nothing is known past its budget)
    out[:, grid > runs["nfev"].max()] = np.nan
    return out


def _reference(problem_runs: pd.DataFrame) -> float:
    """``f*`` where known, else the best value any run found on the problem."""
    f_star = problem_runs["f_star"].dropna()
    return float(f_star.iloc[0]) if len(f_star) else float(problem_runs["fun"].min())


def _grid(runs: pd.DataFrame, points: int = 160, log: bool = True, start: float = 1.0) -> np.ndarray:
    top = max(2.0, float(runs["nfev"].max()))
    g = np.geomspace(start, top, points) if log else np.linspace(start, top, points)
    return np.unique(np.round(g))


def _band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median and quartiles over runs; a run that has not evaluated yet counts as +inf, so a
    quantile shows only once enough runs have started (no interpolation across runs).
    """
    filled = np.where(np.isnan(curves), np.inf, curves)
    out = [np.percentile(filled, q, axis=0, method="inverted_cdf") for q in (50, 25, 75)]
    return tuple(np.where(np.isinf(v), np.nan, v) for v in out)  # type: ignore[return-value]


def _ylabel(runs: pd.DataFrame) -> str:
    return "best f - f*" if runs["f_star"].notna().all() else "best f - f* (f* unknown: best f found)"


def plot_convergence(runs: pd.DataFrame, traces: pd.DataFrame, path: Path) -> bool:
    problems = list(dict.fromkeys(runs["problem"]))
    styles = {a: _style(i) for i, a in enumerate(dict.fromkeys(runs["algorithm"]))}  # one look in every panel
    fig, axes = _figure(len(problems))
    for ax, prob in zip(axes, problems, strict=True):
        sub = runs[runs["problem"] == prob]
        grid, ref = _grid(sub), _reference(sub)
        for algo, g in sub.groupby("algorithm", sort=False):
            med, lo, hi = _band(_curves(g, traces, grid, ref))
            (line,) = ax.step(grid, med, where="post", label=f"{algo} ({len(g)})", **styles[algo])
            ax.fill_between(grid, lo, hi, step="post", alpha=0.2, color=line.get_color(), linewidth=0)
        ax.set(xscale="log", yscale="log", title=prob, xlabel="function evaluations", ylabel=_ylabel(sub))
        ax.legend(fontsize="small")
    fig.suptitle("Convergence: median and inter-quartile range over runs", fontsize="medium")
    fig.savefig(path, dpi=100)
    return True


def plot_ecdf(runs: pd.DataFrame, traces: pd.DataFrame, targets: Sequence[float], path: Path) -> bool:
    known = runs[runs["f_star"].notna()]
    beside = known["algorithm"].nunique() > _LEGEND_INSIDE
    fig, (ax,) = _figure(1, 8.4 if beside else 6.4, 4.4)
    _draw_ecdf(ax, known, traces, targets, f"Runtime ECDF, targets |f - f*| <= {', '.join(f'{t:g}' for t in targets)}")
    if len(known):
        where = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0)} if beside else {"loc": "upper left"}
        ax.legend(fontsize="small", **where)
    fig.savefig(path, dpi=100)
    return True


def _draw_ecdf(
    ax: Any,
    known: pd.DataFrame,
    traces: pd.DataFrame,
    targets: Sequence[float],
    title: str,
    styles: dict[str, dict[str, str]] | None = None,
) -> None:
    """One runtime-ECDF panel: a curve per algorithm over the (problem, target) pairs of ``known``."""
    if known.empty:
        ax.text(0.5, 0.5, "no problem has a known f*", ha="center", transform=ax.transAxes)
    hits = first_hits(known, traces, targets)
    for i, (algo, g) in enumerate(known.groupby("algorithm", sort=False)):
        style = styles[algo] if styles else _style(i)
        x, w = _ecdf_points(g, hits, targets)
        order = np.argsort(x, kind="stable")
        x, y = x[order], np.cumsum(w[order])
        finite = np.isfinite(x)
        budget = float((g["nfev"] / g["n"]).max())  # of a single run; restarts may go past it
        xf, yf = x[finite], y[finite]
        top = yf[-1] if xf.size else 0.0
        start, end = (min(0.5, float(xf[0])), max(budget, float(xf[-1]))) if xf.size else (0.5, budget)
        (line,) = ax.step(np.r_[start, xf, end], np.r_[0.0, yf, top], where="post", label=algo, **style)
        reached = np.searchsorted(xf, budget, side="right")  # COCO's mark: the curve at the largest budget
        ax.plot([budget], [yf[reached - 1] if reached else 0.0], "x", color=line.get_color())
    ax.set(
        xscale="log",
        ylim=(-0.02, 1.02),
        xlabel="function evaluations / dimension",
        ylabel="fraction of (problem, target) pairs",
        title=title,
    )
    ax.grid(alpha=0.3)


def plot_ecdf_groups(
    runs: pd.DataFrame, traces: pd.DataFrame, targets: Sequence[float], folder: Path, stem: str
) -> list[Path]:
    """COCO's ECDF views of a suite study: one figure per dimension (``<stem>_ecdf_<n>d.png``),
    one panel for all functions and one per function group (the runs' ``group`` tag, which a
    ``suite`` problem entry sets: COCO's five BBOB groups). Nothing when no run has a group.
    """
    groups = runs["tags"].map(lambda t: (t or {}).get("group"))
    known = runs.assign(group=groups)[groups.notna() & runs["f_star"].notna()]
    if known.empty:
        return []
    styles = {a: _style(i) for i, a in enumerate(dict.fromkeys(known["algorithm"]))}
    order = list(dict.fromkeys(known["group"]))
    written = []
    for n, ng in known.groupby("n", sort=True):
        fig, axes = _figure(len(order) + 1, 4.4, 3.4)
        label = f"{ng['problem'].nunique()} problems x {len(targets)} targets"
        _draw_ecdf(axes[0], ng, traces, targets, f"n = {n}: all functions ({label})", styles)
        for ax, group in zip(axes[1:], order, strict=True):
            sub = ng[ng["group"] == group]
            _draw_ecdf(ax, sub, traces, targets, f"n = {n}: {group} ({sub['problem'].nunique()} problems)", styles)
        axes[0].legend(fontsize="x-small", loc="upper left")
        fig.suptitle(
            f"Runtime ECDF per function group, n = {n}, targets |f - f*| <= {', '.join(f'{t:g}' for t in targets)}",
            fontsize="medium",
        )
        path = folder / f"{stem}_ecdf_{n}d.png"
        fig.savefig(path, dpi=90)
        written.append(path)
    return written


_RESTART_SAMPLES = 100  # simulated runtimes per (problem, target) pair, as COCO draws them


def simulated_runtimes(
    hits: np.ndarray, totals: np.ndarray, rng: np.random.Generator, samples: int = _RESTART_SAMPLES
) -> np.ndarray:
    """COCO's simulated restarts: runtimes of an algorithm restarted until it reaches a target.

    ``hits`` are the runs' evaluations at their first hit (NaN: never), ``totals`` their
    evaluations in all. A sample draws runs uniformly with replacement until one that hit:
    the evaluations of the failed draws plus that run's hit time. Drawing until a success is a
    geometric number of failures, each a uniform failed run, then a uniform successful run.
    No run hit: every sample is ``inf``. The mean tends to ERT (Hansen et al., COCO).
    """
    hit = ~np.isnan(hits)
    if not hit.any():
        return np.full(samples, np.inf)
    success_times, failed_totals = hits[hit], totals[~hit]
    runtimes: np.ndarray = success_times[rng.integers(0, success_times.size, samples)]
    if failed_totals.size:
        failures = rng.geometric(hit.mean(), samples) - 1
        owner = np.repeat(np.arange(samples), failures)
        drawn = failed_totals[rng.integers(0, failed_totals.size, owner.size)]
        runtimes = runtimes + np.bincount(owner, weights=drawn, minlength=samples)
    return runtimes


def _ecdf_points(g: pd.DataFrame, hits: pd.DataFrame, targets: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Simulated-restart runtimes (evaluations / n; inf when no run reached the target) with
    weights that make each (problem, target) pair count once. Seeded per algorithm, so a plot
    is the same on every run of the report.
    """
    xs, ws = [], []
    n_pairs = g["problem"].nunique() * len(targets)
    rng = np.random.default_rng(zlib.crc32(str(g["algorithm"].iloc[0]).encode()))
    for _, pg in g.groupby("problem", sort=False):
        h = hits.loc[pd.MultiIndex.from_frame(pg[KEY])]
        dim = float(pg["n"].iloc[0])
        totals = pg["nfev"].to_numpy(float)
        for t in targets:
            xs.append(simulated_runtimes(h[t].to_numpy(float), totals, rng) / dim)
            ws.append(np.full(_RESTART_SAMPLES, 1.0 / (_RESTART_SAMPLES * n_pairs)))
    return np.concatenate(xs), np.concatenate(ws)


def _tolerance(row: pd.Series) -> float:
    tags, stopping = row["tags"] or {}, row["stopping"] or {}
    value = tags.get("tolerance", stopping.get("target_gap"))
    return float(value) if isinstance(value, (int, float)) and value > 0 else math.nan


def plot_precision_time(runs: pd.DataFrame, path: Path) -> bool:
    tol = runs.apply(_tolerance, axis=1) if len(runs) else pd.Series(dtype=float)
    r = runs.assign(tol=tol.to_numpy()).dropna(subset=["tol"])
    if r["tol"].nunique() < 1 or r.empty:
        return False
    r = r.assign(k=(-np.log10(r["tol"])).round(2))
    reached = np.where(r["f_star"].notna(), (r["fun"] - r["f_star"]).abs() <= r["tol"], r["success"].astype(bool))
    r = r.assign(reached=reached.astype(float))
    fig, (ax_t, ax_s) = _figure(2)
    for algo, g in r.groupby("algorithm", sort=False):
        s = g.groupby("k").agg(time=("time", "mean"), reached=("reached", "mean")).sort_index()
        ax_t.plot(s.index, s["time"], "o-", label=algo)
        ax_s.plot(s.index, s["reached"], "o-", label=algo)
    ax_t.set(yscale="log", xlabel="k (tolerance 10^-k)", ylabel="mean time per run (s)", title="Time against precision")
    ax_s.set(
        ylim=(-0.02, 1.02),
        xlabel="k (tolerance 10^-k)",
        ylabel="fraction of runs within tolerance",
        title="Success against precision",
    )
    for ax in (ax_t, ax_s):
        ax.set_xticks(sorted(r["k"].unique()))
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=100)
    return True


def _step(row: pd.Series) -> float:
    value = (row["tags"] or {}).get("step")
    if value is None:
        from optframe.spec import parse_chain

        try:
            stages = parse_chain(row["algorithm_spec"])
        except ValueError:
            return math.nan
        values = [s.kwargs["step"] for s in stages if "step" in s.kwargs]
        value = values[-1] if values else None
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan


def last_stage_steps(runs: pd.DataFrame, traces: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Runs and traces re-counted in steps of each run's last stage, for a stage that costs one
    evaluation per step after its start point (MDFP): a trace point at evaluation ``nfev`` is
    step ``nfev - e - 1``, where ``e`` counts the evaluations of the earlier stages (negative
    steps: what those stages found before the last one started). A run's ``nfev`` becomes the
    last stage's step count.
    """

    def before_last(stages: Any) -> int:
        return int(sum(s.get("nfev", 0) for s in stages[:-1])) if isinstance(stages, list) and stages else 0

    offset = runs.set_index(KEY)["stages"].map(before_last) + 1
    shifted = traces.assign(
        nfev=traces["nfev"].to_numpy(float) - offset.reindex(pd.MultiIndex.from_frame(traces[KEY])).to_numpy(float)
    )
    steps = runs["nfev"].to_numpy(float) - offset.to_numpy(float)
    return runs.assign(nfev=np.maximum(steps, 1.0)), shifted.dropna(subset=["nfev"])


def plot_step_sizes(runs: pd.DataFrame, traces: pd.DataFrame, path: Path) -> bool:
    steps = runs.apply(_step, axis=1) if len(runs) else pd.Series(dtype=float)
    r = runs.assign(step=steps.to_numpy()).dropna(subset=["step"])
    if r.empty:
        return False
    r, traces = last_stage_steps(r, traces)
    problems = list(dict.fromkeys(r["problem"]))
    fig, axes = _figure(len(problems))
    for ax, prob in zip(axes, problems, strict=True):
        sub = r[r["problem"] == prob]
        grid, ref = _grid(sub, log=False, start=0.0), _reference(sub)
        shared = sub.groupby("step")["algorithm"].nunique().max() > 1
        for (step, algo), g in sorted(sub.groupby(["step", "algorithm"], sort=False), key=lambda kv: kv[0]):
            med, _, _ = _band(_curves(g, traces, grid, ref))
            ax.step(grid, med, where="post", label=f"step={step:g}" + (f" ({algo})" if shared else ""))
        ax.set(yscale="log", title=prob, xlabel="iterations of the last stage (MDFP steps)", ylabel=_ylabel(sub))
        ax.legend(fontsize="small")
    fig.suptitle("Error for each step size\n(median over runs)", fontsize="medium")
    fig.savefig(path, dpi=100)
    return True


__all__ = [
    "GROUP",
    "plot_convergence",
    "plot_ecdf",
    "plot_precision_time",
    "plot_step_sizes",
    "simulated_runtimes",
    "write_plots",
]
