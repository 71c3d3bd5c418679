"""
A URDF robot reaching a target
==============================

Any serial chain of a URDF description becomes an :class:`~optframe.ik.Arm`
(``Arm.from_urdf``, parsed by yourdfpy, the ``[urdf]`` extra). The arm here is the test suite's
``tests/fixtures/odd_arm.urdf``: six moving joints (revolute, prismatic and continuous), fixed
joints folded into their neighbours, tilted origins and odd axes. It reaches a position and
orientation taken from a configuration drawn in its joint box; the figure shows the arm at its
zero configuration and at the solution, with the target frame.
"""
# ruff: noqa: D400 (sphinx-gallery: the first line is the example's title, underlined)

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from optframe.ik import Arm, solve_ik

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
urdf = next(
    p / "tests" / "fixtures" / "odd_arm.urdf"
    for p in (here, *here.parents)
    if (p / "tests" / "fixtures" / "odd_arm.urdf").is_file()
)
arm = Arm.from_urdf(urdf, base_link="world", tip_link="tcp")
print(arm, arm.joint_names)

lo, hi = arm.sample_box()
q_goal = lo + np.random.default_rng(3).random(len(lo)) * (hi - lo)
pose = np.asarray(arm.fk(q_goal)).reshape(4, 4)  # a reachable 4x4 target pose
res = solve_ik(arm, pose, seed=0)
best = res.best
print(
    f"success {res.success}: position error {best.position_error:.1e} m, "
    f"orientation error {best.rotation_error:.1e} rad, joints {np.round(best.q, 3)}"
)

fig = plt.figure(figsize=(6, 5.4))
ax = fig.add_subplot(projection="3d")
for q, style, label in ((np.zeros(len(lo)), "--o", "zero configuration"), (best.q, "-o", "solution")):
    origins = arm.frames(np.clip(q, lo, hi))[:, :3, 3]
    ax.plot(*origins.T, style, lw=2.5, ms=3, label=label)
for axis, colour in zip(range(3), ("r", "g", "b"), strict=True):
    ax.plot(*np.column_stack([pose[:3, 3], pose[:3, 3] + 0.1 * pose[:3, axis]]), color=colour, lw=1.5)
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
ax.set_zlabel("z (m)")
ax.set_title(f"{arm.name}: reaching the target (pos. error {best.position_error:.0e} m)")
ax.legend(fontsize=8)
fig.tight_layout()
