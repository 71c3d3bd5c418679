"""
A chain with restarts on Rastrigin
==================================

``*`` after a stage or a group repeats it until the run's budget, target or time ends the run;
each repetition gets a fresh random stream spawned from the run's seed. Here
``(em(m=10, max_iter=20)>bfgs)*`` restarts the paper-style hybrid (a short EM, then BFGS from its
best point) on the 5-D Rastrigin function, whose many regularly spaced local minima trap a single
descent; every stage of every restart is an entry of ``Result.stages``, with its own slice of the
run's trace, so the figure colours the best-so-far value by restart.
"""
# ruff: noqa: D400 (sphinx-gallery: the first line is the example's title, underlined)

import matplotlib.pyplot as plt
import numpy as np

import optframe

res = optframe.minimize(
    "hedar:rastrigin(n=5)", method="(em(m=10, max_iter=20)>bfgs)*", seed=2, max_evals=6_000, target=1e-8
)
print(f"f = {res.fun:.3g} after {res.nfev} evaluations ({res.stop_reason}); {len(res.stages)} stages")
for stage in res.stages[:6]:
    print(f"  {stage.method:28s} f = {stage.fun:8.4f}  nfev = {stage.nfev:4d}  {stage.message}")

nfev, best = np.asarray(res.trace, dtype=float).T
fig, ax = plt.subplots(figsize=(6.4, 4.0))
ax.step(nfev, np.maximum(best, 1e-10), where="post", color="k", lw=1, label="best so far")
start = 0
for i, stage in enumerate(res.stages):
    end = start + stage.nfev
    if stage.method.startswith("em"):
        ax.axvspan(start, end, color=f"C{(i // 2) % 10}", alpha=0.25, lw=0)
    start = end
once = optframe.minimize("hedar:rastrigin(n=5)", method="em(m=10, max_iter=20)>bfgs", seed=2, max_evals=6_000)
n1, b1 = np.asarray(once.trace, dtype=float).T
ax.step(n1, np.maximum(b1, 1e-10), where="post", color="tab:red", ls="--", label="the same chain once")
print(f"without restarts: f = {once.fun:.3g} after {once.nfev} evaluations ({once.stop_reason})")
ax.set_yscale("log")
ax.set_xlabel("function evaluations")
ax.set_ylabel("best f so far (f* = 0)")
ax.set_title("(em>bfgs)* on Rastrigin(5): shaded, each restart's EM stage")
ax.legend()
fig.tight_layout()
