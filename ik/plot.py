"""Drawing an arm in its IK solutions (matplotlib 3D; the ``plot`` extra)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .arm import Arm


def plot_solutions(arm: Arm, result: Any, path: str, *, max_panels: int = 16) -> None:
    """Write a PNG with one 3D panel per solution (or the closest pose of a failure): the links
    as a polyline through the frame origins, the target frame's axes, and the errors.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result.solutions or ([] if result.q is None else [result])
    rows = rows[:max_panels]
    if not rows:
        raise ValueError("nothing to plot: the result has no configuration")
    cols = min(4, len(rows))
    lines = math.ceil(len(rows) / cols)
    fig = plt.figure(figsize=(4.0 * cols, 4.0 * lines))
    Tt = result.target.T
    reach = _reach(arm)
    for k, s in enumerate(rows):
        ax = fig.add_subplot(lines, cols, k + 1, projection="3d")
        origins = arm.frames(s.q)[:, :3, 3]
        ax.plot(origins[:, 0], origins[:, 1], origins[:, 2], "-o", color="tab:blue", lw=2.5, ms=3)
        ax.scatter(*origins[0], color="k", s=30)
        for axis, colour in zip(range(3), ("r", "g", "b"), strict=True):
            tip = Tt[:3, 3] + 0.15 * reach * Tt[:3, axis]
            ax.plot(*np.column_stack([Tt[:3, 3], tip]), color=colour, lw=1.5)
        ax.set_title(f"{k + 1}: pos {s.position_error:.1e} m, rot {s.rotation_error:.1e} rad", fontsize=8)
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_zlim(-reach, reach)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    fig.suptitle(f"{arm.name}: {len(rows)} configuration(s)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _reach(arm: Arm) -> float:
    """A bound on the distance from the base to the tool."""
    return arm.reach()
