"""``kind = "solutions"`` tables: the distinct final points of the runs, clustered, with the
reference points of the study file matched to them and evaluated by the problem.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .query import TableSpecError, is_missing
from .table_cells import cells, row_groups
from .table_spec import BuiltTable, TableSpec


def _display(X: Any, spec: TableSpec) -> Any:
    import numpy as np

    return np.degrees(X) if spec.degrees else np.asarray(X, dtype=float)


def _distance(A: Any, b: Any, period: float | None) -> Any:
    """Max absolute coordinate difference between the rows of ``A`` and ``b`` (wrapped by ``period``)."""
    import numpy as np

    d = np.asarray(A, dtype=float) - np.asarray(b, dtype=float)
    if period:
        d = (d + period / 2) % period - period / 2
    return np.abs(d).max(axis=-1)


def _clusters(X: Any, tol: float, period: float | None) -> list[list[int]]:
    """Greedy clustering of points already sorted best-first: a point joins the first cluster
    whose first (best) point is within ``tol``.
    """
    reps: list[int] = []
    members: list[list[int]] = []
    for i in range(len(X)):
        if reps:
            d = _distance(X[reps], X[i], period)
            j = int(d.argmin())
            if d[j] <= tol:
                members[j].append(i)
                continue
        reps.append(i)
        members.append([i])
    return members


def solutions_table(runs: Any, spec: TableSpec, make_problem: Callable[[str], Any] | None) -> BuiltTable:
    import numpy as np
    import pandas as pd

    built = BuiltTable(spec)
    period = spec.period if spec.period is not None else (360.0 if spec.degrees else None)
    groups = row_groups(runs, spec.rows) if len(runs) else []
    if not groups:
        built.parts.append(("", pd.DataFrame()))
    for key, group in groups:
        group = group[[x is not None for x in group["x"]]].sort_values("fun", kind="stable")
        label = ", ".join(f"{f.label} {k}" for f, k in zip(spec.rows, key, strict=True))
        if group.empty:
            built.parts.append((f"{label}: no runs", pd.DataFrame()))
            continue
        X = _display(np.array(group["x"].tolist(), dtype=float), spec)
        clusters = _clusters(X, spec.tolerance, period)
        ref = np.array(spec.reference, dtype=float) if spec.reference else np.empty((0, X.shape[1]))
        if ref.size and ref.shape[1] != X.shape[1]:
            raise TableSpecError(
                f"table {spec.name!r}: reference points have {ref.shape[1]} coordinates, the runs' points {X.shape[1]}"
            )
        reps = np.array([X[c[0]] for c in clusters])
        nearest = [int(_distance(reps, r, period).argmin()) for r in ref]
        matched = [
            n
            for n, r in zip(nearest, ref, strict=True)
            if spec.match is None or float(_distance(reps[n], r, period)) <= spec.match
        ]
        # solutions numbered like the reference rows they match, then the others
        order = list(dict.fromkeys(matched)) + [i for i in range(len(clusters)) if i not in matched]
        number = {c: n + 1 for n, c in enumerate(order)}
        rows = []
        for c in order:
            sub = group.iloc[clusters[c]]
            rows.append({"#": number[c], **_coords(reps[c], spec), "runs": len(sub), **cells(sub, spec.columns)})
        n_runs = len(group)
        built.parts.append(
            (
                f"{label}: {len(clusters)} distinct points from {n_runs} runs "
                f"(within {spec.tolerance:g}{' deg' if spec.degrees else ''} = one point)",
                pd.DataFrame(rows),
            )
        )
        if len(ref):
            built.parts.append(
                (
                    "Reference points: the nearest point found, and the reference's own values",
                    _reference_rows(group, ref, reps, nearest, number, spec, period, make_problem),
                )
            )
    return built


def _coords(x: Any, spec: TableSpec) -> dict[str, float]:
    unit = " (deg)" if spec.degrees else ""
    return {f"x{i + 1}{unit}": float(v) for i, v in enumerate(x)}


def _reference_rows(
    group: Any,
    ref: Any,
    reps: Any,
    nearest: list[int],
    number: dict[int, int],
    spec: TableSpec,
    period: float | None,
    make_problem: Callable[[str], Any] | None,
) -> Any:
    """One row per reference point: nearest solution, its distance, and the point's own values
    (the problem evaluates it as if a run had ended there).
    """
    import pandas as pd

    pseudo = _pseudo_runs(group, ref, spec, make_problem)
    rows = []
    for i, r in enumerate(ref):
        dist = float(_distance(reps[nearest[i]], r, period))
        row: dict[str, Any] = {"ref": i + 1, **_coords(r, spec), "nearest #": number[nearest[i]], "max |diff|": dist}
        if spec.match is not None:
            row[f"within {spec.match:g}"] = "yes" if dist <= spec.match else "no"
        if pseudo is not None:
            row.update(cells(pseudo.iloc[[i]], spec.columns))
        rows.append(row)
    df = pd.DataFrame(rows)
    # columns about the runs' stages mean nothing for a reference point: drop the empty ones
    empty = [c.label for c in spec.columns if c.label in df and all(is_missing(v) for v in df[c.label])]
    return df.drop(columns=empty)


def _pseudo_runs(group: Any, ref: Any, spec: TableSpec, make_problem: Callable[[str], Any] | None) -> Any:
    import numpy as np
    import pandas as pd

    if make_problem is None:
        return None
    first = group.iloc[0]
    try:
        problem = make_problem(first["problem_spec"])
    except Exception:  # e.g. a study plugin this process has not loaded: show the distances only
        return None
    X = np.radians(ref) if spec.degrees else np.asarray(ref, dtype=float)
    fun = np.asarray(problem.evaluate(X), dtype=float).reshape(-1)
    metrics = getattr(problem, "run_metrics", None)
    rows = []
    for x, f in zip(X, fun, strict=True):
        rows.append(
            {
                **first.to_dict(),
                "x": x.tolist(),
                "fun": float(f),
                "success": bool(problem.judge(x, float(f))),
                "extra": metrics(x) if callable(metrics) else None,
                "stages": None,
                "nfev": None,
                "njev": None,
                "nit": None,
                "time": None,
                "stop_reason": None,
            }
        )
    return pd.DataFrame(rows)
