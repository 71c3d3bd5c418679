"""Fixtures shared by the test suite (helpers live in support.py)."""

import pytest

from support import make_sphere


@pytest.fixture
def sphere():
    return make_sphere(True)
