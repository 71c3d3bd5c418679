"""Fixtures shared by the test suite (helpers live in support.py), and the slow switch.

A test marked ``slow`` is the full-size form of a check whose small form runs by default (or a
fault test too long for the default run): it runs only with ``OPTFRAME_SLOW_TESTS=1``. CI runs
``OPTFRAME_SLOW_TESTS=1 python -m pytest -m slow`` before the README's test command, so every
check runs there at full size too.
"""

import os

import pytest

from support import make_sphere

SLOW_TESTS = bool(os.environ.get("OPTFRAME_SLOW_TESTS"))


def pytest_collection_modifyitems(config, items):
    if SLOW_TESTS:
        return
    skip = pytest.mark.skip(reason="slow: set OPTFRAME_SLOW_TESTS=1 to run it (CI does)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def sphere():
    return make_sphere(True)
