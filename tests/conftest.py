"""Fixtures shared by the test suite (helpers live in support.py), the slow switch, and the
warm-up of the compiled kernels.

A test marked ``slow`` is the full-size form of a check whose small form runs by default (or a
fault test too long for the default run): it runs only with ``OPTFRAME_SLOW_TESTS=1``. CI runs
``OPTFRAME_SLOW_TESTS=1 python -m pytest -m slow`` before the README's test command, so every
check runs there at full size too.
"""

import os
import subprocess
import sys

import pytest

from support import make_sphere

SLOW_TESTS = bool(os.environ.get("OPTFRAME_SLOW_TESTS"))


#: Compiles (and caches) the IK engine's numba kernels, about 50 s on a cold cache: the first
#: run in a fresh clone would otherwise spend that in the test that first solves an IK target.
WARM_UP = """
import numpy as np
from optframe.ik import get_robot, solve_ik, solve_ik_batch
arm = get_robot("puma560")
pose = arm.fk(np.full(6, 0.3))
solve_ik(arm, pose, seed=0)
solve_ik_batch(arm, np.stack([pose, pose]), seed=0)
"""


def pytest_sessionstart(session):
    """Compile the IK kernels in a second process while the first tests run (numba's cache is
    shared through the files, so the tests load what it compiled; a test that needs a kernel
    before it is ready compiles it itself, as without the warm-up). Nothing a test checks
    depends on it: the kernels' own cache tests use caches of their own.
    """
    if os.environ.get("OPTFRAME_NO_WARM_UP") or hasattr(session.config, "workerinput"):
        return
    session.config.stash[_WARM_UP] = subprocess.Popen(
        [sys.executable, "-c", WARM_UP], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


def pytest_sessionfinish(session, exitstatus):
    proc = session.config.stash.get(_WARM_UP, None)
    if proc is not None:
        proc.kill()
        proc.wait()


_WARM_UP = pytest.StashKey[subprocess.Popen]()


def pytest_collection_modifyitems(config, items):
    # the benchmarks last: they solve IK targets first thing, before the warm-up is done
    items.sort(key=lambda item: "benchmarks" in item.path.parts)
    if SLOW_TESTS:
        return
    skip = pytest.mark.skip(reason="slow: set OPTFRAME_SLOW_TESTS=1 to run it (CI does)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def sphere():
    return make_sphere(True)
