"""Noise-robust paired timing for ratio benchmarks on a shared machine.

The two callables are timed in interleaved rounds and the minimum per-call time of each is
kept: the minimum is the least disturbed by other processes, and interleaving exposes both
to the same machine state.
"""

from __future__ import annotations

import time
from collections.abc import Callable


def paired_min_times(
    a: Callable[[], object], b: Callable[[], object], *, rounds: int = 30, inner: int = 200
) -> tuple[float, float]:
    """Minimum seconds per call of ``a`` and of ``b`` over interleaved rounds."""
    best_a = best_b = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(inner):
            a()
        t1 = time.perf_counter()
        for _ in range(inner):
            b()
        t2 = time.perf_counter()
        best_a = min(best_a, (t1 - t0) / inner)
        best_b = min(best_b, (t2 - t1) / inner)
    return best_a, best_b
