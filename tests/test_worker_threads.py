"""Study worker processes run with one BLAS thread, as Dask's workers do (its nanny sets
OPENBLAS_NUM_THREADS=1): the workers are the parallelism, and a BLAS pool in each oversubscribes
the cores."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

import threadpoolctl

from optframe.studies.workers import _init_worker, _mp_context, process_identity


def blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in threadpoolctl.threadpool_info() if lib["user_api"] == "blas"]


def test_a_process_worker_has_one_blas_thread():
    import numpy  # noqa: F401  (loads OpenBLAS here, so the worker inherits a loaded pool)

    ctx = _mp_context()
    me = os.getpid()
    with ProcessPoolExecutor(
        1, mp_context=ctx, initializer=_init_worker, initargs=((), ctx.Event(), (me, process_identity(me)))
    ) as pool:
        threads = pool.submit(blas_threads).result(timeout=60)
    assert threads, "numpy's BLAS was not found in the worker"
    assert set(threads) == {1}
