"""
The PUMA 560's eight solutions (the paper's Table 5)
====================================================

The paper's Example 2 asks for every joint configuration of the PUMA 560 that reaches the pose
of theta = (15, 25, 35, 45, 55, 65) deg, with the joint limits released; its Table 5 lists eight.
``solve_ik(..., all_solutions=True, release_limits=True)`` finds them (the compiled multi-start
Levenberg-Marquardt engine stops at the arm's known count of 8), and each is drawn here as a
stick figure through the arm's frame origins (``Arm.frames``, forward kinematics of every
joint), with the target frame's axes at the tool.
"""
# ruff: noqa: D400 (sphinx-gallery: the first line is the example's title, underlined)

import matplotlib.pyplot as plt
import numpy as np

from optframe.ik import get_robot, solve_ik

arm = get_robot("puma560")
target = {"joints": np.radians([15, 25, 35, 45, 55, 65])}
res = solve_ik(arm, target, all_solutions=True, release_limits=True, seed=0)
print(f"{len(res.solutions)} solutions")
for k, s in enumerate(res.solutions, 1):
    print(k, np.round(s.q_deg, 2), f"pos {s.position_error:.1e} m, angle {s.rotation_error:.1e} rad")

T = res.target.T
frames = [arm.frames(s.q)[:, :3, 3] for s in res.solutions]  # base, each joint's frame, the tool
reach = 1.05 * max(float(np.abs(o).max()) for o in frames)  # the axes' half-width: the arm fills its panel
fig = plt.figure(figsize=(10, 5.4))
for k, s in enumerate(res.solutions, 1):
    ax = fig.add_subplot(2, 4, k, projection="3d")
    origins = frames[k - 1]
    ax.plot(*origins.T, "-o", color="tab:blue", lw=2.5, ms=3)
    ax.scatter(*origins[0], color="k", s=20)
    for axis, colour in zip(range(3), ("r", "g", "b"), strict=True):
        ax.plot(*np.column_stack([T[:3, 3], T[:3, 3] + 0.2 * reach * T[:3, axis]]), color=colour, lw=1.2)
    ax.set_title(f"{k}: " + ", ".join(f"{v:.0f}" for v in s.q_deg), fontsize=7)
    for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        setter(-reach, reach)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_zticks([])
fig.suptitle("PUMA 560, Example 2: the eight solutions (joint angles in degrees)")
fig.tight_layout()
