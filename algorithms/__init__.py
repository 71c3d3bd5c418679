"""Algorithm plugins shipped with optframe (installed as ``optframe.algorithms``).

Each module holds one algorithm; they register through the ``optframe.algorithms`` entry
points in ``pyproject.toml``, exactly as a third-party package would.
"""
