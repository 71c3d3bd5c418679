"""The study engine's own needs, the ``[studies]`` extra: imported first by the package, so that
a missing one is one clear error naming the pip command (which ``optframe study`` prints) instead
of an ImportError from deep inside a module.
"""

from optframe.extras import require

STUDIES_EXTRA = ("pandas", "tqdm", "tabulate", "threadpoolctl")

for _module in STUDIES_EXTRA:
    require(_module, "studies", "the study engine (optframe.studies)")
