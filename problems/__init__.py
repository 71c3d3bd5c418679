"""Problem plugins shipped with optframe (installed as ``optframe.problems``).

They register through the ``optframe.problems`` entry points in ``pyproject.toml``.
"""
