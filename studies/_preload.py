"""Imported once by the forkserver before it forks the study's worker processes.

Loading the plugin registry here (every entry point, scipy and nlopt included) means each
worker is forked with it loaded, instead of spending about a second importing it again.
"""

try:
    from optframe.registry import algorithms, problems

    from . import runner  # noqa: F401

    algorithms.names()
    problems.names()
except Exception:  # pragma: no cover - a worker reports the same error on its first run
    pass
